"""Stroke tasks: read from a scenario, traced and timed along the line, planned among the
other arms, and checked by the verifier on the line, whole and pen down."""
import copy
from dataclasses import replace

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from core import SolveSettings, solve
from core.io.scenario import from_dict, resolve
from core.model.errors import CoreError, ScenarioError
from core.model.inverse_kinematics import solve_target
from core.model.limits import JointLimits
from core.model.polyline import drawn_along, nearest_on
from core.model.stroke_timing import follow_path
from core.model.tasks import ToolTarget
from core.planning.stroke_path import sampled, trace
from core.verify.verifier import verify

DOWN = np.diag([1.0, -1.0, -1.0])


def _grid2() -> dict:
    with open(resolve("grid-2")) as f:
        return yaml.safe_load(f)


def _with_strokes(strokes, tasks=None) -> dict:
    data = _grid2()
    data["name"] = "strokes-test"
    data["tasks"] = tasks if tasks is not None else []
    data["strokes"] = strokes
    return data


STROKES = [[[-0.25, 0.1], [-0.1, 0.1], [-0.1, 0.25]],  # an L: one sharp corner
           [[0.1, 0.1], [0.2, 0.15], [0.25, 0.25], [0.2, 0.35]],
           [[-0.05, 0.45], [0.05, 0.45]]]


def test_strokes_are_read_in_both_forms():
    data = _with_strokes(STROKES[:1], tasks=[{"type": "stroke", "name": "line", "points": [[0, 0.3], [0.1, 0.3]],
                                              "draw_speed": 0.05, "either_way": False}])
    sc = from_dict(data)
    line, l_shape = sc.tasks
    assert (line.name, line.draw_speed, line.either_way) == ("line", 0.05, False)
    assert l_shape.name == "stroke-0" and l_shape.either_way
    np.testing.assert_allclose(l_shape.points[:, 2], 0.0)
    assert l_shape.length_m == pytest.approx(0.3)
    assert len(line.targets()) == 1 and len(l_shape.targets()) == 2


@pytest.mark.parametrize("points, why", [
    ([[0.0, 0.3], [0.0, 0.3]], "zero length"),
    ([[0.0, 0.3], [0.1, 0.3], [0.1, 0.4], [0.05, 0.2]], "crosses itself"),
    ([[0.0, 0.3]], "at least two points"),
])
def test_a_bad_stroke_is_named_with_what_is_wrong(points, why):
    with pytest.raises(ScenarioError) as err:
        from_dict(_with_strokes(STROKES[:1] + [points]))
    assert "strokes[1].points" in str(err.value) and "stroke-1" in str(err.value) and why in str(err.value)


def test_a_stroke_no_arm_reaches_whole_is_named():
    far = [[-0.1, 0.3], [-0.1, 1.6]]  # runs off both arms' reach
    data = _with_strokes(STROKES[:1] + [far])
    data["obstacles"][0]["size"] = [1.8, 3.0, 0.05]
    with pytest.raises(CoreError, match="stroke-1"):
        solve(from_dict(data), SolveSettings(method="greedy", baselines=False, smooth=False, shortcut=False))


def test_sampled_keeps_vertices_and_finds_sharp_corners():
    pts, s, corners = sampled(np.array([[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0.11, 0.2, 0.0]]))
    assert np.diff(s).max() <= 0.005 + 1e-12
    assert corners == (20,)  # the right angle at (0.1, 0); the 5.7 deg bend at (0.1, 0.1) is passed
    np.testing.assert_allclose(pts[20], [0.1, 0, 0])


def _traced(grid2_sc, line, speed=0.1, limits=None):
    arm = grid2_sc.scene.arms[0]
    if limits is not None:
        arm = replace(arm, limits=limits)
    q0 = solve_target(arm, ToolTarget(line[0], DOWN, free_yaw=True), np.vstack([arm.rest] * 4), enough=1)[0]
    return arm, trace(arm, line, q0, speed)


def test_the_drawing_follows_the_line_within_the_joint_limits(grid2):
    u = np.linspace(0.0, 1.0, 60)
    line = np.stack([-0.3 + 0.2 * u, 0.3 + 0.05 * np.sin(6 * u), np.zeros_like(u)], axis=1)
    arm, path = _traced(grid2, line)
    m = path.motion
    for peak, lim in ((m.peak_speed(), arm.limits.velocity), (m.peak_acceleration(), arm.limits.acceleration),
                      (m.peak_jerk(), arm.limits.jerk)):
        assert np.all(peak <= lim * (1 + 1e-9))
    ts = np.linspace(m.start_time, m.end_time, 4000)
    tip = arm.tcp_pose(m.at(ts))[:, :3, 3]
    dist, along = nearest_on(tip, line)
    assert dist.max() < 0.3e-3
    assert along[0] < 2e-4 and along[-1] == pytest.approx(path.s[-1], abs=2e-4)  # IK: 0.1 mm
    speed = np.linalg.norm(np.diff(tip, axis=0), axis=1) / np.diff(ts)
    assert speed.max() <= 0.1 * 1.05
    assert m.at_rest(m.start_time) and m.at_rest(m.end_time)


def test_tight_joint_limits_slow_the_drawing_down_not_off_the_line(grid2):
    line = np.array([[-0.3, 0.3, 0.0], [-0.1, 0.3, 0.0]])
    arm, quick = _traced(grid2, line)
    slow_limits = replace(arm.limits, velocity=arm.limits.velocity * 0.05)
    arm_slow, slow = _traced(grid2, line, limits=slow_limits)
    assert slow.duration_s > 2 * quick.duration_s
    assert quick.quickest_s == pytest.approx(quick.duration_s, rel=1e-6)  # the tip's own law: no joint slows it
    assert slow.quickest_s == pytest.approx(quick.quickest_s) and slow.quickest_s < slow.duration_s
    assert np.all(slow.motion.peak_speed() <= slow_limits.velocity * (1 + 1e-9))
    tip = arm.tcp_pose(slow.motion.at(np.linspace(0, slow.duration_s, 2000)))[:, :3, 3]
    assert nearest_on(tip, line)[0].max() < 0.3e-3


@pytest.fixture(scope="module")
def stroke_plan():
    data = _with_strokes(STROKES, tasks=[{"type": "stipple", "name": "dot", "point": [0.0, 0.2]}])
    sc = from_dict(data)
    r = solve(sc, SolveSettings(method="greedy", seed=0, smooth=False, shortcut=False, baselines=False))
    return sc, r


def test_strokes_and_dots_plan_together_and_verify(stroke_plan):
    sc, r = stroke_plan
    assert r.verified, r.report.violations[:3]
    recs = {rec.task: rec for rec in r.plan.tasks}
    assert set(recs) == {"dot", "stroke-0", "stroke-1", "stroke-2"}
    for t in sc.tasks[1:]:
        rec = recs[t.name]
        assert [k for k, _ in rec.events] == ["touch", "lift"]
        (touch, t0), (_, t1) = rec.events
        assert t1 - t0 >= t.length_m / t.draw_speed  # never faster than the drawing speed


def test_the_verifier_names_a_stroke_drawn_off_its_line(stroke_plan):
    sc, r = stroke_plan
    tasks = list(sc.tasks)
    bent = copy.deepcopy(tasks[2])
    pts = bent.points.copy()
    pts[1, 1] += 0.004  # the line asked for runs 4 mm beside the one drawn
    tasks[2] = replace(bent, points=pts)
    rep = verify(r.plan, tasks, clearance_m=sc.clearance())
    what = [v for v in rep.violations if v.kind == "stroke"]
    assert what and "stroke-1" in what[0].what and "off the line" in what[0].what
    assert not [v for v in verify(r.plan, list(sc.tasks), clearance_m=sc.clearance()).violations]


def test_the_verifier_names_a_stroke_drawn_only_in_part(stroke_plan):
    sc, r = stroke_plan
    tasks = list(sc.tasks)
    longer = tasks[3]
    pts = np.vstack([longer.points, longer.points[-1] + [0.03, 0.0, 0.0]])  # 3 cm more asked than drawn
    tasks[3] = replace(longer, points=pts)
    rep = verify(r.plan, tasks, clearance_m=sc.clearance())
    assert any(v.kind in ("stroke", "task") and "stroke-2" in v.what for v in rep.violations)


def test_progress_along_a_closed_line_runs_a_whole_lap_either_way():
    square = np.array([[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0, 0.1, 0], [0, 0, 0]], float)
    u = np.linspace(0.0, 0.4, 401)
    forwards = np.array([_on_square(x) for x in u])
    for pts, ways in ((forwards, [square, square[::-1]]), (forwards[::-1], [square, square[::-1]])):
        line, dist, along = drawn_along(pts, ways)
        assert dist.max() < 1e-9
        assert along[0] == pytest.approx(0.0, abs=1e-9) and along[-1] == pytest.approx(0.4, abs=1e-9)
        assert np.all(np.diff(along) > -1e-12)


def _on_square(x: float) -> list[float]:
    """The point x along the 0.1 m square's outline from (0, 0), counter-clockwise."""
    side, f = divmod(x, 0.1)
    if side >= 4:
        side, f = 3, 0.1
    return [[f, 0, 0], [0.1, f, 0], [0.1 - f, 0.1, 0], [0, 0.1 - f, 0]][int(side)]


def test_the_exported_csv_draws_every_stroke_on_its_line(stroke_plan, tmp_path):
    from core.io.export import write_trajectories_csv
    from core.verify.verifier import verify_csv

    sc, r = stroke_plan
    path = str(tmp_path / "trajectories.csv")
    write_trajectories_csv(path, r.plan)
    rep = verify_csv(path, r.plan, list(sc.tasks), clearance_m=sc.clearance())
    assert rep.ok, rep.violations[:3]
    bent = list(sc.tasks)
    pts = bent[1].points.copy()
    pts[1, 0] += 0.003  # the L's corner asked 3 mm to the side of where the CSV draws it
    bent[1] = replace(bent[1], points=pts)
    what = [v for v in verify_csv(path, r.plan, bent, clearance_m=sc.clearance()).violations if v.kind == "stroke"]
    assert what and "stroke-0" in what[0].what


def test_sources_give_simple_lines_fitted_to_the_width(tmp_path):
    from core.io.stipple import word_image
    from core.io.stroke_sources import picture_strokes, svg_strokes, text_strokes
    from core.model.tasks import stroke_problem

    svg = tmp_path / "z.svg"
    svg.write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">'
                   '<path d="M 10 10 L 90 90 L 10 90 L 90 10" fill="none" stroke="black"/>'
                   '<circle cx="50" cy="50" r="20"/></svg>')
    made = {"text": text_strokes("HI", width_m=0.2, centre=(0.0, 0.3)),
            "svg": svg_strokes(str(svg), width_m=0.2, centre=(0.0, 0.3)),
            "outline": picture_strokes(word_image("HI"), width_m=0.2, centre=(0.0, 0.3)),
            "centre": picture_strokes(word_image("HI"), width_m=0.2, centre=(0.0, 0.3), kind="centre")}
    assert len(made["text"]) == 4 and len(made["outline"]) == 2  # H: 3 lines, I: 1; their 2 outlines
    assert len(made["svg"]) == 3  # the Z-path cut where it crosses itself, and the circle
    for kind, lines in made.items():
        pts = np.vstack(lines)
        assert np.ptp(pts[:, 0]) == pytest.approx(0.2, abs=0.01), kind
        assert pts.mean(axis=0) == pytest.approx([0.0, 0.3], abs=0.03), kind
        assert all(stroke_problem(np.column_stack([ln, np.zeros(len(ln))])) is None for ln in lines), kind
    # centre lines run inside the shapes: shorter than their outlines
    length = {k: sum(np.linalg.norm(np.diff(ln, axis=0), axis=1).sum() for ln in v) for k, v in made.items()}
    assert length["centre"] < length["outline"]


def test_a_source_with_nothing_to_draw_says_so(tmp_path):
    from PIL import Image

    from core.io.stroke_sources import picture_strokes, svg_strokes, text_strokes

    empty = tmp_path / "empty.svg"
    empty.write_text('<svg xmlns="http://www.w3.org/2000/svg"><text x="1" y="1">hi</text></svg>')
    with pytest.raises(CoreError, match="empty.svg: the SVG has no paths"):
        svg_strokes(str(empty), width_m=0.2, centre=(0, 0))
    with pytest.raises(CoreError, match="nothing dark"):
        picture_strokes(Image.new("L", (50, 50), 255), width_m=0.2, centre=(0, 0))
    with pytest.raises(CoreError, match="empty"):
        text_strokes("  ", width_m=0.2, centre=(0, 0))


def test_the_cli_draws_text_onto_a_scenario_and_names_a_bad_source(tmp_path):
    from .conftest import ROOT, cli

    out = tmp_path / "hello.yaml"
    r = cli("draw", "--text", "HELLO", "--on", "grid-2", "--speed", "0.05", "--out", str(out))
    assert r.returncode == 0 and "12 strokes" in r.stdout
    sc = from_dict(yaml.safe_load(out.read_text()))
    assert len(sc.tasks) == 12 and {t.draw_speed for t in sc.tasks} == {0.05}
    assert len(sc.scene.arms) == 2 and sc.scene.obstacles[0].name == "table"
    wave = tmp_path / "wave.yaml"
    r = cli("draw", "--svg", f"{ROOT}/assets/drawings/wave.svg", "--split", "auto", "--out", str(wave))
    assert r.returncode == 0 and "5 strokes" in r.stdout  # the wave in three pieces, the sun, the house
    assert [t.name for t in from_dict(yaml.safe_load(wave.read_text())).tasks][:3] == [
        "stroke-0.1", "stroke-0.2", "stroke-0.3"]
    empty = tmp_path / "empty.svg"
    empty.write_text('<svg xmlns="http://www.w3.org/2000/svg"></svg>')
    r = cli("draw", "--svg", str(empty), "--out", str(tmp_path / "no.yaml"))
    assert r.returncode == 2 and "empty.svg: the SVG has no paths" in r.stderr
    assert not (tmp_path / "no.yaml").exists()


def test_a_stroke_is_started_at_the_end_its_arm_reaches_sooner():
    from core.model.plan import Plan
    from core.planning.pair_planner import sooner_end, time_through
    from core.search.sequence import Problem

    sc = from_dict(_with_strokes(STROKES))
    pb = Problem.build(sc, seed=0)
    plan = Plan.initial(sc.scene)
    picked = {}
    for (i, a), goal in pb.reach.goals.items():
        turned = goal.options[0]  # either way: the other end is always an option
        assert turned.alternative == 1 - goal.alternative
        np.testing.assert_array_equal(turned.stroke.q, goal.stroke.q[::-1])
        assert turned.stroke.duration_s == pytest.approx(goal.stroke.duration_s)
        arm = sc.scene.arms[a]
        times = [time_through(g, arm.limits, 0.0, arm.rest[None])[0] for g in (goal, turned)]
        got = sooner_end(goal, plan, a, 0.0)
        assert got.alternative == (goal, turned)[int(np.argmin(times))].alternative
        assert any(o.alternative != got.alternative for o in got.options)  # the other end stays an option
        picked[(i, a)] = got.alternative
    assert set(picked.values()) == {0, 1}  # some strokes are turned round, some not


def test_a_long_stroke_is_cut_into_equal_pieces_that_meet():
    from core.model.tasks import Stroke

    line = Stroke("wave", np.array([[0, 0, 0], [0.3, 0, 0], [0.3, 0.1, 0]], float), 0.05, False)
    pieces = line.pieces(0.15)
    assert [p.name for p in pieces] == ["wave.1", "wave.2", "wave.3"]
    assert [p.length_m for p in pieces] == pytest.approx([0.4 / 3] * 3)
    for a, b in zip(pieces, pieces[1:]):
        np.testing.assert_allclose(a.points[-1], b.points[0])  # one line of ink
    assert all(p.draw_speed == 0.05 and not p.either_way for p in pieces)
    assert line.pieces(0.5) == [line]
    drawn = np.vstack([pieces[0].points] + [p.points[1:] for p in pieces[1:]])
    assert nearest_on(drawn, line.points)[0].max() < 1e-12  # on the original line, vertices kept
    assert any(np.allclose(q, [0.3, 0, 0]) for q in drawn)


def test_split_strokes_auto_cuts_only_what_is_a_large_share():
    data = _with_strokes([[[-0.25, 0.1], [0.25, 0.1]], [[-0.1, 0.4], [-0.05, 0.4]], [[0.05, 0.4], [0.1, 0.4]]])
    data["split_strokes_m"] = "auto"  # 0.6 m of line over 2 x 2 arms: pieces of at most 0.15 m
    sc = from_dict(data)
    assert [t.name for t in sc.tasks] == ["stroke-0.1", "stroke-0.2", "stroke-0.3", "stroke-0.4", "stroke-1",
                                          "stroke-2"]
    data["split_strokes_m"] = -1
    with pytest.raises(ScenarioError, match="split_strokes_m"):
        from_dict(data)
    data["split_strokes_m"] = 0.2
    data["precedence"] = [["stroke-0", "stroke-1"]]
    with pytest.raises(ScenarioError, match="stroke 'stroke-0' would be split, but the precedence names it"):
        from_dict(data)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.02, 0.3), st.integers(0, 2))
def test_any_smooth_joint_path_is_timed_within_the_limits_through_its_samples(seed, speed, corners):
    """follow_path on random smooth joint paths (sines over 0.1-0.4 m of line, some stops):
    within every limit, at rest at the ends and the stops, past every sample in order."""
    rng = np.random.default_rng(seed)
    K, n = int(rng.integers(5, 60)), 7
    s = np.sort(rng.uniform(0.0, rng.uniform(0.1, 0.4), K))
    s[0] = 0.0
    s = np.maximum.accumulate(s + np.arange(K) * 1e-4)
    amp, freq, phase = rng.uniform(0.05, 1.0, n), rng.uniform(1.0, 20.0, n), rng.uniform(0, 6.3, n)
    q = np.sin(s[:, None] * freq + phase) * amp
    stops = rng.choice(np.arange(1, K - 1), size=min(corners, K - 2), replace=False) if K > 2 else []
    limits = JointLimits(rng.uniform(0.5, 2.5, n), rng.uniform(2.0, 15.0, n), rng.uniform(50.0, 5000.0, n))
    m = follow_path(q, s, np.asarray(stops, int), speed, limits)
    for peak, lim in ((m.peak_speed(), limits.velocity), (m.peak_acceleration(), limits.acceleration),
                      (m.peak_jerk(), limits.jerk)):
        assert np.all(peak <= lim * (1 + 1e-6))
    for k in sorted({0, K - 1, *map(int, stops)}):
        hits = np.flatnonzero(np.all(np.abs(m.positions - q[k]) < 1e-9, axis=1))
        assert len(hits) and any(m.at_rest(m.times[h]) for h in hits)
    # every sample is passed, in order (sampled every millisecond: within what a joint moves then)
    ts = np.arange(m.start_time, m.end_time + 1e-3, 1e-3)
    x = m.at(ts)
    near = [int(np.argmin(np.abs(x - qk).max(axis=1))) for qk in q]
    assert all(np.abs(x[i] - qk).max() < 1e-3 * limits.velocity.max() for i, qk in zip(near, q))
    assert near == sorted(near)
