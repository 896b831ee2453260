"""The search on Ray: the same results as serially, on a private local instance and on a
cluster started the way a user starts one (`ray start --head`)."""
import json
import os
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


def test_search_on_ray_equals_the_serial_search(grid2, tmp_path):
    from core.solve import solve

    kw = dict(method="descent", time_limit_s=600.0, seed=0, max_evaluations=12, baselines=False, smooth=False)
    serial = solve(grid2, workers=1, **kw)
    on_ray = solve(grid2, workers=2, ray_address="local", **kw)  # a private two-actor instance
    assert not ray.is_initialized()  # stopped again: it was ours
    assert on_ray.evaluations == serial.evaluations == 12
    assert [p.makespan for p in on_ray.log] == [p.makespan for p in serial.log]
    assert [p.status for p in on_ray.log] == [p.status for p in serial.log]
    for a, b in zip(on_ray.plan.trajectories, serial.plan.trajectories):
        np.testing.assert_array_equal(a.times, b.times)
        np.testing.assert_array_equal(a.positions, b.positions)

    # a cluster of its own (head with two CPUs), joined by address from the command line
    port = _free_port()
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
    ray_cli = os.path.join(os.path.dirname(sys.executable), "ray")
    temp = os.path.join("/tmp", f"ray-test-{port}")  # short: Ray's socket paths have a length limit
    subprocess.run([ray_cli, "start", "--head", f"--port={port}", "--num-cpus=2", "--include-dashboard=false",
                    f"--temp-dir={temp}"], check=True, capture_output=True, env=env, timeout=120)
    try:
        out = tmp_path / "on-cluster"
        r = subprocess.run([sys.executable, "-m", "core", "solve", "grid-2", "--ray", f"127.0.0.1:{port}",
                            "--workers", "2", "--max-evaluations", "12", "--time-limit", "600", "--seed", "0",
                            "--no-baselines", "--no-smooth", "--no-png", "-q", "--out", str(out)],
                           capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
        assert r.returncode == 0, r.stdout + r.stderr
        summary = json.loads((out / "summary.json").read_text())
        assert summary["sequences_evaluated"] == 12 and summary["verified"]
        assert summary["makespan"] == pytest.approx(serial.makespan, abs=0.0)
    finally:
        subprocess.run([ray_cli, "stop", "--force"], capture_output=True, env=env, timeout=120)


def test_an_unreachable_cluster_is_a_clear_error(grid2):
    from core.model.errors import CoreError
    from core.solve import solve

    with pytest.raises(CoreError, match="Ray cluster"):
        solve(grid2, method="descent", max_evaluations=2, baselines=False, smooth=False,
              ray_address=f"127.0.0.1:{_free_port()}")
