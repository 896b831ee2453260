import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest
import yaml

from core.io.scenario import load, resolve

from .conftest import ROOT, cli

KEYS = {"scenario", "method", "seed", "makespan", "lower_bound", "gap", "greedy_makespan", "single_arm_makespan",
        "sequences_evaluated", "mean_seconds_per_sequence", "median_seconds_per_sequence", "cache_hit_rate",
        "verified", "violations", "csv", "sequence", "scene", "shortcutting"}


def run(*args, timeout=300):
    """The CLI as a user starts it: its own interpreter (`python -m core`)."""
    return subprocess.run([sys.executable, "-m", "core", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=timeout)


@pytest.fixture(scope="module")
def four_dots(tmp_path_factory):
    with open(resolve("grid-2")) as f:
        data = yaml.safe_load(f)
    data["name"] = "four-dots"
    data["tasks"] = data["tasks"][:4]
    path = tmp_path_factory.mktemp("scen") / "four.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


@pytest.fixture(scope="module")
def solved(four_dots, tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "res"
    r = run("solve", four_dots, "--max-evaluations", "6", "--time-limit", "120", "--out", str(out), "--no-png",
            "-q", "--seed", "3")
    assert r.returncode == 0, r.stdout + r.stderr
    return out, r


def test_solve_writes_every_file_with_the_documented_keys(solved):
    out, r = solved
    assert "verified" in r.stdout
    with open(out / "summary.json") as f:
        s = json.load(f)
    assert KEYS <= set(s)
    assert s["verified"] is True and s["violations"] == []
    assert s["shortcutting"].startswith("graph shortcutting: ")  # after the search, in the time it left
    assert s["method"] == "descent" and s["seed"] == 3 and s["sequences_evaluated"] == 6
    assert s["lower_bound"] <= s["makespan"] <= s["greedy_makespan"] + 1e-9
    assert len(s["sequence"]) == 4 and {"task", "robot"} <= set(s["sequence"][0])
    rob = s["scene"]["robots"][0]
    assert os.path.isabs(rob["urdf"]) and os.path.isfile(rob["urdf"]) and len(rob["base_pose"]) == 4
    assert s["scene"]["obstacles"][0]["name"] == "table"
    with open(out / "trajectories.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][0] == "time" and "left/joint1" in rows[0] and len(rows[0]) == 15 and len(rows) > 50
    with open(out / "tasks.csv") as f:
        tasks = list(csv.DictReader(f))
    assert {t["task"] for t in tasks} == {x["task"] for x in s["sequence"]}
    with open(out / "progress.csv") as f:
        prog = list(csv.DictReader(f))
    assert len(prog) == 6 and "best_makespan" in prog[0]
    assert (out / "makespan.html").stat().st_size > 1000
    assert "MeshCat.Viewer" in (out / "animation.html").read_text()
    # the clearance planned for, proven, and how near each pair class came, with the pair and the time
    c = s["clearance"]
    assert c["setting_m"] == 0.005 and c["certified"] is True and s["csv"]["certified"] is True
    near = c["plan"]["arm-obstacle"]
    assert near["min_m"] >= 0.005 - 1e-5 and near["certified_min_m"] >= 0.005 - 1e-5
    assert near["pair"][1] == "table" and near["time_s"] >= 0 and set(c["plan"]) >= {"arm-arm", "arm-object"}
    assert "certified collision-free and 5 mm clear" in r.stdout and "arm-obstacle:" in r.stdout


def test_solve_keeps_the_clearance_asked_for(four_dots, tmp_path):
    out = tmp_path / "wide"
    r = cli("solve", four_dots, "--method", "greedy", "--clearance", "12", "--out", str(out), "--no-png", "-q")
    assert r.returncode == 0, r.stdout + r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["clearance"]["setting_m"] == pytest.approx(0.012) and s["clearance"]["certified"]
    assert all(v["min_m"] is None or v["min_m"] >= 0.012 - 1e-5 for k, v in s["clearance"]["plan"].items()
               if k != "self")
    r = cli("verify", str(out))
    assert r.returncode == 0 and "clearance 12 mm (as planned)" in r.stdout, r.stdout
    r = cli("verify", str(out), "--clearance", "40")  # asked for more than it was planned with: named
    assert r.returncode == 1 and "less than the 40 mm clearance" in r.stdout, r.stdout
    r = cli("solve", four_dots, "--clearance", "80", "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "from 0 to 50 mm" in r.stderr


def test_verify_accepts_the_result_and_catches_a_tampered_plan(solved, tmp_path):
    out, _ = solved
    r = cli("verify", str(out))
    assert r.returncode == 0 and "verified" in r.stdout, r.stdout + r.stderr
    bad = tmp_path / "bad"
    shutil.copytree(out, bad)
    plan = json.loads((bad / "plan.json").read_text())
    tr = plan["trajectories"][0]
    # the same motion twice as fast: velocities x2, accelerations x4, jerks x8
    tr["times"] = [t * 0.5 for t in tr["times"]]
    tr["velocities"] = [[v * 2 for v in row] for row in tr["velocities"]]
    tr["accelerations"] = [[a * 4 for a in row] for row in tr["accelerations"]]
    (bad / "plan.json").write_text(json.dumps(plan))
    r = cli("verify", str(bad))
    assert r.returncode == 1 and "velocity-limit" in r.stdout and "acceleration-limit" in r.stdout
    assert "NOT verified: plan.json" in r.stdout, r.stdout


def test_verify_checks_the_csv_a_controller_runs(solved, tmp_path):
    out, _ = solved
    bad = tmp_path / "fast"
    shutil.copytree(out, bad)
    rows = (bad / "trajectories.csv").read_text().splitlines()
    sped = [rows[0]] + [",".join([f"{float(r.split(',')[0]) / 5:.6f}"] + r.split(",")[1:]) for r in rows[1:]]
    (bad / "trajectories.csv").write_text("\n".join(sped) + "\n")
    r = cli("verify", str(bad))
    assert r.returncode == 1, r.stdout
    assert "plan.json: verified" in r.stdout and "NOT verified: trajectories.csv" in r.stdout
    assert "velocity-limit" in r.stdout


def test_csv_at_a_chosen_rate_with_velocity_and_acceleration_columns(four_dots, tmp_path):
    r = cli("solve", four_dots, "--method", "greedy", "--out", str(tmp_path / "k"), "--no-png", "--rate", "1000",
            "--csv-columns", "position", "velocity", "acceleration")
    assert r.returncode == 0, r.stdout + r.stderr
    with open(tmp_path / "k" / "trajectories.csv") as f:
        rows = list(csv.reader(f))
    assert (
        len(rows[0]) == 1 + 3 * 14 and rows[0][15] == "left/joint1/velocity" and rows[0][-1].endswith("/acceleration")
    )
    assert float(rows[2][0]) - float(rows[1][0]) == pytest.approx(0.001)
    s = json.loads((tmp_path / "k" / "summary.json").read_text())
    assert s["verified"] and s["csv"]["verified"] and s["csv"]["rate_hz"] == 1000
    limits = s["scene"]["robots"][0]["limits"]
    assert limits[0]["acceleration"] == 15.0 and limits[0]["jerk"] == 7500.0
    assert limits[0]["acceleration_source"] == "joint_limits.yaml"


def test_greedy_method_and_bad_input(four_dots, tmp_path):
    r = cli("solve", four_dots, "--method", "greedy", "--out", str(tmp_path / "g"), "--no-png", "--no-smooth")
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "g" / "summary.json").read_text())
    assert s["method"] == "greedy" and s["makespan"] == pytest.approx(s["greedy_makespan"])
    r = cli("solve", "no-such-scenario", "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "error:" in r.stderr
    r = cli("verify", str(tmp_path / "nothing-here"))
    assert r.returncode == 2 and "summary.json" in r.stderr


def test_reproduce_script_writes_its_table(four_dots, tmp_path):
    out = tmp_path / "rep"
    r = subprocess.run([sys.executable, "examples/reproduce.py", "--scenarios", four_dots, "--time-limit", "3",
                        "--out", str(out)], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    table = (out / "table.md").read_text()
    assert "| four-dots | 0 |" in table and "vs greedy" in table
    assert list(out.glob("*.html"))


@pytest.mark.skipif(shutil.which("chromium") is None, reason="plotly's PNG export needs a Chromium")
def test_makespan_png_is_written(four_dots, tmp_path):
    r = cli("solve", four_dots, "--method", "greedy", "--out", str(tmp_path / "p"), "--no-smooth")
    assert r.returncode == 0, r.stderr
    png = tmp_path / "p" / "makespan.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("sig,status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_solve_writes_its_best_verified_plan(four_dots, tmp_path, sig, status):
    """Ctrl-C reaches the whole process group (workers included), as a terminal sends it."""
    import selectors

    out = tmp_path / "int"
    p = subprocess.Popen([sys.executable, "-m", "core", "solve", four_dots, "--time-limit", "120", "--workers", "2",
                          "--out", str(out), "--no-png"], cwd=ROOT, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        # piped, the progress is one line per new best: the first says the search is under way
        seen, sel = [], selectors.DefaultSelector()
        sel.register(p.stderr, selectors.EVENT_READ)
        until = time.time() + 120
        while time.time() < until and not any("sequences, best" in line for line in seen):
            if sel.select(timeout=1.0):
                line = p.stderr.readline()
                if not line:
                    break
                seen.append(line)
        assert any("sequences, best" in line for line in seen), "".join(seen)
        os.killpg(p.pid, sig)
        stdout, rest = p.communicate(timeout=120)
        stderr = "".join(seen) + rest
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode == status, stdout + stderr
    assert "Traceback" not in stderr, stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["interrupted"] == signal.Signals(sig).name and s["stopped_early"] and s["verified"], s
    assert (out / "trajectories.csv").is_file() and (out / "plan.json").is_file()
    assert f"interrupted by {signal.Signals(sig).name}" in stdout


def test_progress_piped_into_a_log_writes_short_lines_not_a_rewritten_bar():
    import io

    from core.cli import _Progress
    from core.search.descent import Progress

    log = io.StringIO()
    progress = _Progress(120.0, stream=log, every_s=30.0)
    bests = [9.0, 9.0, 8.5, 8.5, 8.5, 8.5, 8.0]
    for k, (wall, best) in enumerate(zip([1, 2, 3, 10, 40, 45, 50], bests)):
        progress(Progress(wall, k + 1, 0, best, best, "complete", best, 0.5, 0, 0, 1.0))
    progress.close()
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue()
    # the first best, each improvement (3 s, 50 s) and one line after 30 s without one (40 s)
    assert [ln.split(":")[0].strip() for ln in lines] == ["1.0 s", "3.0 s", "40.0 s", "50.0 s"], lines
    assert "7 sequences, best 8.00 s" in lines[-1]


def test_the_time_limit_is_the_whole_wall_clock(four_dots, tmp_path):
    """Baselines, search, verification, smoothing and the files share one budget, the search
    getting some of it. Past the budget only what cannot be cut may run on: the evaluation
    under way (the longest one logged), the final verifications and the files (timed here by
    doing them again, under the same load), and a smoothing stretch; the speed target itself
    lives in `benchmarks/bench_budget.py`. A machine slow enough that the baselines use the
    budget up must say so, and a budget three times as long must leave the search its share."""
    from core import SolveSettings, solve, write
    from core.verify.verifier import verify

    sc = load(four_dots)
    for budget in (8.0, 24.0):
        t0 = time.perf_counter()
        r = solve(sc, SolveSettings(time_limit_s=budget, seed=0, out_dir=str(tmp_path / f"b{budget:.0f}"), png=False))
        took = time.perf_counter() - t0
        assert r.verified, r.why_not_verified()
        t1 = time.perf_counter()
        verify(r.plan, sc.tasks, clearance_m=r.clearance_m)
        write(r, str(tmp_path / f"again{budget:.0f}"))
        tail = time.perf_counter() - t1
        longest = max((p.seconds for p in r.log), default=0.0)
        assert took <= budget * 1.2 + longest + 3 * tail + 2.0, (budget, took, longest, tail)
        if r.evaluations > 0:
            return
        assert any("no search" in n for n in r.notes), r.notes
    raise AssertionError(f"no search within {budget:.0f} s: {r.notes}")


def test_a_budget_smaller_than_the_baselines_says_what_it_skipped(grid2, tmp_path):
    from core import SolveSettings, solve

    r = solve(grid2, SolveSettings(time_limit_s=0.1, seed=0, out_dir=str(tmp_path / "c")))
    assert r.evaluations == 0 and r.plan is not None and r.report.ok  # the better baseline, verified
    assert any("no search" in n for n in r.notes), r.notes
    assert "time budget was used up" in r.smoothing or "out of time" in r.smoothing, r.smoothing
    assert "makespan.png" not in r.files
    summary = json.loads((tmp_path / "c" / "summary.json").read_text())
    assert any("makespan.png skipped" in n for n in summary["notes"]), summary["notes"]


def test_a_scenario_built_in_memory_is_written_without_its_file(tmp_path):
    import yaml

    from core import SolveSettings, solve
    from core.io.scenario import from_dict

    with open(resolve("grid-2")) as f:
        data = yaml.safe_load(f)
    data["tasks"] = data["tasks"][:2]
    sc = from_dict(data)  # no file behind it
    r = solve(sc, SolveSettings(method="greedy", seed=0, out_dir=str(tmp_path / "m"), png=False))
    assert "scenario.yaml" not in r.files and "plan.json" in r.files and r.verified
    summary = json.loads((tmp_path / "m" / "summary.json").read_text())
    assert summary["verified"] and any("not read from a file" in n for n in summary["notes"])


def test_a_stop_before_anything_was_planned_still_returns_the_greedy_plan(four_dots):
    from core import SolveSettings, Stop, solve

    stop = Stop()
    stop.set("stopped")
    r = solve(load(four_dots), SolveSettings(seed=0), stop=stop)
    assert r.stopped == "stopped" and r.evaluations == 0 and r.single_arm is None
    assert r.plan is not None and r.verified and r.makespan == pytest.approx(r.greedy_makespan)
    assert any("stopped early" in n for n in r.notes), r.notes


def test_a_best_plan_that_fails_verification_gives_way_to_the_next_and_its_smoothing_is_dropped(four_dots,
                                                                                                monkeypatch):
    """The best plan is verified in another process while it is smoothed: when it fails, the
    note says so, its smoothing is not used, and the next best plan (verified, smoothed) is
    the one returned."""
    import core.api.run as run_module
    from core import SolveSettings, solve
    from core.verify.verifier import verify

    sc = load(four_dots)
    settings = SolveSettings(seed=0, max_evaluations=6, time_limit_s=120, png=False)
    best = solve(sc, settings).evaluation

    def strict(plan, tasks, **kw):  # the search's best plan fails (in whichever process checks it)
        rep = verify(plan, tasks, **kw)
        if abs(plan.makespan - best.makespan) < 1e-9:
            rep = type(rep)(**{**rep.__dict__, "violations": ["a violation made up by the test"]})
        return rep

    monkeypatch.setattr(run_module, "verify", strict)
    r = solve(sc, settings)
    assert any(f"a plan of makespan {best.makespan:.2f} s failed verification (a violation made up by the test); "
               "taking the next best" in n for n in r.notes), r.notes
    assert r.verified and r.evaluation.makespan > best.makespan and r.plan.makespan > best.makespan - 1e-9
