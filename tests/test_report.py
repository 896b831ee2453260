"""The results generator: `python -m benchmarks.report` plans the scenarios it is given and
writes the table into RESULTS.md and between the README's markers, stamped with the commit."""
import yaml

from benchmarks import report
from core.io.scenario import resolve


def test_the_report_writes_its_table_into_results_and_the_readme(tmp_path):
    with open(resolve("grid-2")) as f:
        data = yaml.safe_load(f)
    data["name"] = "three-dots"
    data["tasks"] = data["tasks"][:3]
    scenario = tmp_path / "three.yaml"
    scenario.write_text(yaml.safe_dump(data))
    readme = tmp_path / "README.md"
    readme.write_text("# guide\n\n<!-- results:begin -->\nold table\n<!-- results:end -->\n\nthe rest\n")
    results = tmp_path / "RESULTS.md"
    report.main([str(scenario), "--time-limit", "8", "--workers", "1", "--results", str(results),
                 "--readme", str(readme)])
    text = readme.read_text()
    assert "old table" not in text and text.endswith("the rest\n")
    rows = [line for line in text.splitlines() if line.startswith("| three-dots |")]
    assert len(rows) == 1
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    assert cells[:2] == ["three-dots", "2 / 3 Stipple"] and cells[report.HEAD.index("verified")] == "yes"
    assert float(cells[2].removesuffix(" s")) > 0 and cells[report.HEAD.index("makespan / bound")].endswith("x")
    section = results.read_text()
    assert "## report" in section and "commit " in section and "| three-dots |" in section
    assert "python -m benchmarks.report --time-limit 8" in section


def test_a_benchmark_that_prints_writes_what_it_printed(tmp_path, capsys):
    from benchmarks.results import recorded

    path = tmp_path / "RESULTS.md"
    with recorded("bench_demo", path=str(path)):
        print("| what | figure |")
        print("| one | 1.0 |")
    assert "| one | 1.0 |" in capsys.readouterr().out  # still printed
    text = path.read_text()
    assert "## bench_demo" in text and "python -m benchmarks.bench_demo" in text and "| one | 1.0 |" in text
    with recorded("bench_other", path=str(path)):
        print("second")
    assert "| one | 1.0 |" in path.read_text() and "second" in path.read_text()  # sections side by side
