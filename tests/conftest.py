import contextlib
import io
import os
import shutil
import socket
import subprocess
import sysconfig

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMIUM_ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"]
"""Debian's chromium, headless under Playwright, WebGL in software (meshcat's canvas)."""
ERD = os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix", "share", "example-robot-data", "robots")


def cli(*args: str) -> subprocess.CompletedProcess:
    """`python -m core ARGS` run in this process (`core.cli.main`): the exit status and what it
    printed, as a subprocess would give them, without a fresh interpreter's start-up per call.
    The tests of what needs a process of its own (signals, the entry point) start one."""
    from core.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse's usage errors
            code = exc.code if isinstance(exc.code, int) else 2
    return subprocess.CompletedProcess(["python", "-m", "core", *args], code, out.getvalue(), err.getvalue())


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def erd_panda_urdf() -> str:
    path = os.path.join(ERD, "panda_description", "urdf", "panda.urdf")
    assert os.path.isfile(path), "example-robot-data is a test requirement (requirements-dev.txt)"
    return path


@pytest.fixture(scope="session")
def erd_ur5_urdf() -> str:
    path = os.path.join(ERD, "ur_description", "urdf", "ur5_robot.urdf")
    assert os.path.isfile(path)
    return path


@pytest.fixture(scope="session")
def grid2():
    from core.io import scenario

    return scenario.load("grid-2")


@pytest.fixture(scope="session")
def grid4():
    from core.io import scenario

    return scenario.load("grid-4")


@pytest.fixture(scope="session")
def bin2():
    from core.io import scenario

    return scenario.load("bin-2")


def random_configs(model, n, rng):
    return rng.uniform(model.lower, model.upper, (n, model.dof))


@pytest.fixture(scope="session")
def bin2_problem(bin2):
    """bin-2 as a search problem, shared: its static-path cache fills once per worker."""
    from core.search.sequence import Problem

    return Problem.build(bin2, seed=0)


@pytest.fixture(scope="session")
def five_dots(tmp_path_factory):
    """grid-2 with five dots, as a search problem: small enough to evaluate many sequences."""
    import yaml

    from core.io.scenario import load, resolve
    from core.search.sequence import Problem

    with open(resolve("grid-2")) as f:
        data = yaml.safe_load(f)
    data["name"] = "five-dots"
    data["tasks"] = [t for t in data["tasks"] if t["name"] in ("dot-00", "dot-03", "dot-05", "dot-10", "dot-15")]
    path = tmp_path_factory.mktemp("scen") / "five.yaml"
    path.write_text(yaml.safe_dump(data))
    return Problem.build(load(str(path)), seed=0)


SLOW_FIRST = (
    "test_browser.py", "test_ray.py::test_search_on_a_ray_cluster", "test_notebooks.py::test_notebook_runs",
    "test_app.py::test_stop", "test_app.py::test_run_a_greedy", "test_baselines.py::test_lower_bound_holds",
    "test_estimate.py::test_the_estimate_times_motions_blocked", "test_collision.py::test_broad_phase_never",
    "test_notebooks.py::test_run_sh", "test_scenarios_plan.py", "test_sweep.py", "test_solve.py",
)
"""Tests that take the longest, run first: the two workers (`pytest -n 2`, which takes tests
one at a time, `--maxschedchunk 1` in pytest.ini) then end together instead of one of
them finishing a long test alone."""


def pytest_collection_modifyitems(items):
    def rank(item):
        return next((k for k, s in enumerate(SLOW_FIRST) if s in item.nodeid), len(SLOW_FIRST))

    items.sort(key=rank)
