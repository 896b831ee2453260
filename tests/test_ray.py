"""The search on Ray: the same results as serially, on a cluster started the way a user
starts one (`ray start --head`)."""
import json
import os
import secrets
import socket
import subprocess
import sys

import numpy as np
import pytest

from .conftest import ROOT

ray = pytest.importorskip("ray", reason="Ray is the cluster extra; the test command installs it")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_search_on_a_ray_cluster_equals_the_serial_search(five_dots, tmp_path):
    """A cluster started the way a user starts one (`ray start --head`, two CPUs), joined by
    address from the command line: every sequence's makespan and the plan as serially."""
    import csv

    from core import SolveSettings, solve

    scenario = five_dots.scenario
    serial = solve(scenario, SolveSettings(seed=0, max_evaluations=6, time_limit_s=600, baselines=False, smooth=False))
    assert serial.evaluations == 6
    # Ray's default is token authentication: every node and client of one cluster shares a token
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0", RAY_AUTH_TOKEN=secrets.token_hex(32))
    ray_cli = os.path.join(os.path.dirname(sys.executable), "ray")
    for _ in range(2):  # a loaded machine can make the head miss Ray's own start-up timeouts: once more
        port = _free_port()
        temp = os.path.join("/tmp", f"ray-test-{port}")  # short: Ray's socket paths have a length limit
        started = subprocess.run([ray_cli, "start", "--head", f"--port={port}", "--num-cpus=2",
                                  "--include-dashboard=false", f"--temp-dir={temp}"], capture_output=True, text=True,
                                 env=env, timeout=180)
        if started.returncode == 0:
            break
        subprocess.run([ray_cli, "stop", "--force"], capture_output=True, env=env, timeout=120)
    assert started.returncode == 0, started.stdout[-2000:] + started.stderr[-2000:]
    try:
        out = tmp_path / "on-cluster"
        r = subprocess.run([sys.executable, "-m", "core", "solve", scenario.source, "--ray", f"127.0.0.1:{port}",
                            "--workers", "2", "--max-evaluations", "6", "--time-limit", "600", "--seed", "0",
                            "--no-baselines", "--no-smooth", "--no-png", "-q", "--out", str(out)],
                           capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
        assert r.returncode == 0, r.stdout + r.stderr
        summary = json.loads((out / "summary.json").read_text())
        assert summary["sequences_evaluated"] == 6 and summary["verified"]
        assert summary["makespan"] == pytest.approx(serial.makespan, abs=0.0)
        with open(out / "progress.csv") as f:
            rows = list(csv.DictReader(f))
        assert [row["status"] for row in rows] == [p.status for p in serial.log]
        assert [row["makespan"] for row in rows] == [f"{p.makespan:.4f}" if np.isfinite(p.makespan) else ""
                                                     for p in serial.log]
        plan = json.loads((out / "plan.json").read_text())
        for traj, ours in zip(plan["trajectories"], serial.plan.trajectories):
            np.testing.assert_allclose(traj["positions"], ours.positions, rtol=0, atol=1e-12)
    finally:
        subprocess.run([ray_cli, "stop", "--force"], capture_output=True, env=env, timeout=120)


def test_an_unreachable_cluster_is_a_clear_error():
    """An address nobody answers is one clear error at once, before any work (the search
    makes its pool first: `core.search.pools.make_pool`)."""
    from core.model.errors import CoreError
    from core.search.pools import make_pool

    with pytest.raises(CoreError, match="cannot reach the Ray cluster at '127.0.0.1:"):
        make_pool(None, workers=2, ray_address=f"127.0.0.1:{_free_port()}")
