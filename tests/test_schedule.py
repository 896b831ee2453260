"""The plan graph (schedule.json): built from a verified plan, checked by the verifier, and
what keeps perturbed executions apart where the clock alone does not."""
import json

import numpy as np
import pytest

from core.execution.graph import build_schedule
from core.execution.simulate import Perturbation, execute
from core.model.errors import CoreError
from core.model.schedule import Schedule
from core.verify.schedule import check_schedule

from .conftest import cli


@pytest.fixture(scope="module")
def crossing(five_dots):
    """Five dots planned greedily at the scenario's clearance (the arms take turns in the
    middle), its plan graph and tasks."""
    from core.planning.task_planner import PlannerSettings
    from core.search.baselines import greedy_sequence
    from core.search.sequence import Problem, evaluate

    sc = five_dots.scenario
    pb = Problem.build(sc, seed=0, settings=PlannerSettings(clearance_m=sc.clearance()))
    ev = evaluate(pb, greedy_sequence(pb))
    assert ev.ok
    return ev.plan, build_schedule(ev.plan, sc.clearance()), sc.tasks


def test_a_plan_nearer_than_the_clearance_cannot_be_ordered(five_dots):
    """Planned without a clearance, the arms pass nearer than 4 mm: no graph, and the error says where."""
    from core.search.baselines import greedy_sequence
    from core.search.sequence import evaluate

    plan = evaluate(five_dots, greedy_sequence(five_dots)).plan
    with pytest.raises(CoreError, match=r"no plan graph: left and right pass within [\d.]+ mm near t="):
        build_schedule(plan, 0.005)


def _without(schedule: Schedule, e: int) -> Schedule:
    return Schedule(schedule.arms, schedule.joints, schedule.times, schedule.positions,
                    np.delete(schedule.edges, e, axis=0), schedule.clearance_m, schedule.resolution_s)


def test_the_graph_orders_every_meeting_and_its_edges_point_forward(crossing):
    plan, schedule, _ = crossing
    assert len(schedule.edges) > 0 and schedule.clearance_m == pytest.approx(0.004)
    assert check_schedule(plan, schedule) == []
    for sa, sn, ta, tn in schedule.edges:  # the timed plan is one of its executions: no cycle, no wait
        assert sa != ta and schedule.times[sa][sn] <= schedule.times[ta][tn] + 1e-9
    for tr, t, q in zip(plan.trajectories, schedule.times, schedule.positions):
        assert t[0] == 0 and t[-1] >= tr.end_time - 1e-9 and np.allclose(tr.at(t), q)
    V, cycle = schedule.knowledge()
    assert V is not None and cycle == []


def test_a_needed_edge_taken_away_is_named(crossing):
    plan, schedule, _ = crossing
    # edges between close instants order arms that follow each other closely: likely needed
    gap = [abs(schedule.times[sa][sn] - schedule.times[ta][tn]) for sa, sn, ta, tn in schedule.edges]
    named = 0
    for e in np.argsort(gap)[:8]:
        bad = check_schedule(plan, _without(schedule, int(e)))
        if bad:
            v = bad[0]
            assert v.kind == "schedule" and set(v.robots) == {"left", "right"} and v.pair is not None
            assert "nodes" in v.what and "not ordered" in v.what
            named += 1
            break
    assert named == 1


def test_a_cycle_and_a_moved_node_are_errors(crossing):
    plan, schedule, _ = crossing
    sa, sn, ta, tn = schedule.edges[0]
    back = np.vstack([schedule.edges, [[ta, tn + 1, sa, max(sn - 1, 0)]]])
    looped = Schedule(schedule.arms, schedule.joints, schedule.times, schedule.positions, back,
                      schedule.clearance_m, schedule.resolution_s)
    assert looped.knowledge()[0] is None
    assert "cycle" in check_schedule(plan, looped)[0].what
    moved = [p.copy() for p in schedule.positions]
    moved[0][3] += 0.01
    off = Schedule(schedule.arms, schedule.joints, schedule.times, tuple(moved), schedule.edges,
                   schedule.clearance_m, schedule.resolution_s)
    assert "node 3 is" in check_schedule(plan, off)[0].what


def test_the_file_round_trips_and_bad_files_are_named(crossing, tmp_path):
    _, schedule, _ = crossing
    path = tmp_path / "schedule.json"
    schedule.write(str(path))
    back = Schedule.read(str(path))
    assert back.arms == schedule.arms and np.array_equal(back.edges, schedule.edges)
    assert all(np.array_equal(a, b) for a, b in zip(back.times, schedule.times))
    data = json.loads(path.read_text())
    data["edges"][0]["to"]["arm"] = "middle"
    with pytest.raises(CoreError, match="edge 0 names arm 'middle'"):
        Schedule.from_dict(data)


def test_late_arms_collide_by_the_clock_and_not_through_the_graph(crossing):
    plan, schedule, tasks = crossing
    hits = {"graph": 0, "clock": 0}
    rng = np.random.default_rng(3)
    for _ in range(4):
        p = Perturbation.draw(rng, plan)
        for mode in hits:
            run = execute(plan, tasks, schedule, p, mode)
            hits[mode] += run.collided
            if mode == "graph":
                assert run.violations == () and run.makespan_s >= plan.makespan - 1e-6
    assert hits["graph"] == 0 and hits["clock"] >= 1, hits
    # unperturbed, the graph changes little: an arm waits a step at most where an edge joins two
    # instants (the simulator's arms see each other once per step), and the plan's makespan is kept
    still = Perturbation(np.zeros(2), np.ones(2), np.full(2, np.inf), np.zeros(2))
    run = execute(plan, tasks, schedule, still, "graph", check=False)
    assert np.all(run.waited_s < 0.05) and run.makespan_s == pytest.approx(plan.makespan, abs=0.05)


def test_solve_writes_the_graph_and_execute_replays_it(tmp_path):
    import yaml

    from core.io.scenario import resolve

    with open(resolve("grid-2")) as f:
        data = yaml.safe_load(f)
    data["tasks"] = data["tasks"][5:8]
    scen = tmp_path / "three.yaml"
    scen.write_text(yaml.safe_dump(data))
    out = tmp_path / "res"
    r = cli("solve", str(scen), "--method", "greedy", "--no-png", "--no-smooth", "-q", "--out", str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["schedule"]["file"] == "schedule.json" and summary["schedule"]["edges"] >= 0
    assert (out / "ros2_bag" / "ros2_bag.mcap").is_file() and (out / "ros2_bag" / "metadata.yaml").is_file()
    r = cli("verify", str(out))
    assert r.returncode == 0 and "schedule.json: every pair of segments" in r.stdout, r.stdout
    r = cli("execute", str(out), "--runs", "2", "--mode", "graph")
    assert r.returncode == 0 and "graph: 0/2 runs collided" in r.stdout, r.stdout
    assert (out / "execution.csv").read_text().count("\n") == 3
    r = cli("execute", str(out), "--runs", "2", "--min-speed", "0")
    assert r.returncode == 2 and "min speed" in r.stderr


def test_the_ros2_bag_reads_back_as_the_plan(crossing, tmp_path):
    """Every arm's JointTrajectory, read back with rosbags, is plan.json's knots (1e-9)."""
    from core.io.ros2 import read_trajectories, write_bag

    plan, _, _ = crossing
    mcap = write_bag(str(tmp_path / "bag"), plan, rate_hz=50)
    assert mcap.endswith(".mcap")
    back = read_trajectories(str(tmp_path / "bag"))
    assert set(back) == {a.name for a in plan.scene.arms}
    for arm, tr in zip(plan.scene.arms, plan.trajectories):
        got = back[arm.name]
        assert got["joint_names"] == list(arm.model.joint_names)
        np.testing.assert_allclose(got["times"], tr.times, rtol=0, atol=1e-9)
        for key, want in (("positions", tr.positions), ("velocities", tr.velocities),
                          ("accelerations", tr.accelerations)):
            np.testing.assert_allclose(got[key], want, rtol=0, atol=1e-9)
    with pytest.raises(CoreError, match="cannot read the rosbag2"):
        read_trajectories(str(tmp_path / "nothing"))


def test_an_arm_that_never_moves_has_one_segment_and_holds_nobody_up(five_dots):
    """A single-arm plan: the idle arm's chain is one segment where it stays, and a perturbed
    run through the graph finishes (no arm waits for an arm that never goes anywhere)."""
    from core.planning.task_planner import PlannerSettings
    from core.search.baselines import single_arm_sequences
    from core.search.sequence import Problem, evaluate

    sc = five_dots.scenario
    pb = Problem.build(sc, seed=0, settings=PlannerSettings(clearance_m=sc.clearance()))
    plan = evaluate(pb, single_arm_sequences(pb)[0]).plan
    idle = [r for r, tr in enumerate(plan.trajectories) if tr.end_time == 0]
    assert idle
    schedule = build_schedule(plan, sc.clearance())
    assert all(len(schedule.times[r]) == 2 for r in idle)
    p = Perturbation(np.array([0.5, 0.3]), np.array([0.7, 0.8]), np.array([0.0, 1.0]), np.array([0.5, 0.5]))
    run = execute(plan, sc.tasks, schedule, p, "graph")
    assert run.violations == () and np.isfinite(run.makespan_s)


def test_the_graph_built_in_another_process_is_the_one_built_here_and_its_errors_come_back(crossing, five_dots):
    """The plan graph built in a forked process while the CSV is verified (`Forked`): the
    same graph as `build_schedule`, also when its process is gone before the answer (built
    here then); and the error of a graph that cannot be made comes back raised."""
    from core.api.forked import Forked
    from core.search.baselines import greedy_sequence
    from core.search.sequence import evaluate

    plan, schedule, _ = crossing
    for kill in (False, True):
        job = Forked(build_schedule, plan, five_dots.scenario.clearance())
        if kill:
            job._proc.kill()
        got = job.result()
        assert np.array_equal(got.edges, schedule.edges)
        assert all(np.array_equal(a, b) for a, b in zip(got.times, schedule.times))
    too_near = evaluate(five_dots, greedy_sequence(five_dots)).plan  # planned without a clearance
    with pytest.raises(CoreError, match="no plan graph: left and right pass within"):
        Forked(build_schedule, too_near, 0.005).result()


def test_segment_bounds_never_exceed_the_distance(bin2_problem):
    """What the plan graph stands on: for cells of two arms' clocks (a cube carried, others
    resting), the bound `SegmentBounds` gives is at most the distance FCL measures between
    the two arms' groups at instants anywhere inside the cell, each arm at its own instant;
    and it proves some cells apart."""
    import fcl

    from core.search.baselines import greedy_sequence
    from core.search.sequence import evaluate
    from core.verify.sweeps import SegmentBounds

    plan = evaluate(bin2_problem, greedy_sequence(bin2_problem), upto=3).plan
    assert plan.objects and any(track.carries for track in plan.objects)
    sb = SegmentBounds(plan)
    rng = np.random.default_rng(2)
    C = 40
    ends = [tr.end_time for tr in plan.trajectories]
    a0, b0 = rng.uniform(0, ends[0], C), rng.uniform(0, ends[1], C)
    a1, b1 = a0 + rng.uniform(0.0, 0.4, C), b0 + rng.uniform(0.0, 0.4, C)
    margin, _, _ = sb.bounds(0, 1, a0, a1, b0, b1, 0.0)
    req = fcl.DistanceRequest()
    pairs = sb.cross[(0, 1)]
    slot_x, slot_y = sb.slot[(0, 1)]
    for c in range(C):
        s, u = rng.uniform(a0[c], a1[c], 4), rng.uniform(b0[c], b1[c], 4)
        Ps, Pu = sb._group_poses(0, s), sb._group_poses(1, u)
        nearest = np.inf
        for k in range(4):
            for p, (x, y) in enumerate(pairs):
                a, b = sb.shapes[x], sb.shapes[y]
                A, B = Ps[k, slot_x[p]], Pu[k, slot_y[p]]
                a.obj.setTransform(fcl.Transform(A[:3, :3], A[:3, 3]))
                b.obj.setTransform(fcl.Transform(B[:3, :3], B[:3, 3]))
                d = fcl.distance(a.obj, b.obj, req, fcl.DistanceResult())
                nearest = min(nearest, max(d, 0.0))  # FCL says -1 where they overlap
        assert margin[c] <= nearest + 1e-9, (c, margin[c], nearest)
    assert (margin > 0).sum() >= C // 4
