import copy
import os

import numpy as np
import pytest
import yaml

from core.io import scenario
from core.model.errors import CoreError, ScenarioError
from core.model.tasks import PickPlace, Stipple

from .conftest import ROOT, cli

BUILTIN = ["bin-2", "grid-2", "grid-4", "logo-large", "logo-small", "strokes-2", "svg-2"]


def test_builtin_scenarios_load():
    assert scenario.builtin_names() == BUILTIN
    counts = {n: (len(s.scene.arms), len(s.tasks)) for n in BUILTIN for s in [scenario.load(n)]}
    assert counts == {
        "bin-2": (2, 6),
        "grid-2": (2, 16),
        "grid-4": (4, 16),
        "logo-large": (2, 31),
        "logo-small": (2, 31),
        "strokes-2": (2, 10),
        "svg-2": (2, 5),
    }


def test_grid2_geometry_as_specified(grid2):
    bases = [a.base[:3, 3] for a in grid2.scene.arms]
    np.testing.assert_allclose(bases, [[-0.4, 0, 0], [0.4, 0, 0]])
    pts = np.array([t.point for t in grid2.tasks])
    np.testing.assert_allclose(np.ptp(pts[:, :2], axis=0), [0.3, 0.3])
    np.testing.assert_allclose(pts[:, :2].mean(axis=0), [0.0, 0.3], atol=1e-12)
    assert np.all(pts[:, 2] == 0.0)


def test_grid4_corners_turned_to_centre(grid4):
    for a in grid4.scene.arms:
        x, y = a.base[:2, 3]
        assert abs(abs(x) - 0.5) < 1e-12 and abs(abs(y) - 0.45) < 1e-12
        forward = a.base[:2, 0]
        to_centre = -np.array([x, y]) / np.hypot(x, y)
        assert abs(np.degrees(np.arccos(forward @ np.array([np.sign(-x), 0.0])))) == pytest.approx(45.0)
        assert forward @ to_centre > 0.99


@pytest.mark.parametrize("name,size", [("logo-small", (0.08, 0.09)), ("logo-large", (0.30, 0.3375))])
def test_logo_dots(name, size):
    sc = scenario.load(name)
    pts = np.array([t.point[:2] for t in sc.tasks])
    assert len(pts) == 31
    np.testing.assert_allclose(np.ptp(pts, axis=0), size, atol=1e-3)
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2) + np.eye(31)
    assert d.min() >= 0.00999


def test_bin2_layout(bin2):
    sc = bin2.scene
    np.testing.assert_allclose([a.base[:2, 3] for a in sc.arms], [[-0.5, -0.1], [0.5, 0.1]])
    assert len(sc.objects) == 6 and all(np.allclose(o.size, 0.06) for o in sc.objects)
    assert all(isinstance(t, PickPlace) for t in bin2.tasks)
    walls = [o for o in sc.obstacles if "wall" in o.name]
    assert len(walls) == 8 and all(np.isclose(w.size[2], 0.1) for w in walls)


def _write(tmp_path, data, name="s.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data) if not isinstance(data, str) else data)
    return str(p)


def _grid2_data():
    with open(scenario.resolve("grid-2")) as f:
        return yaml.safe_load(f)


def _mutate(fn):
    d = copy.deepcopy(_grid2_data())
    fn(d)
    return d


BAD = [
    ("missing field", lambda d: d.pop("robots"), "'robots'", "is required"),
    ("wrong type", lambda d: d["robots"][0]["base"].__setitem__("xyz", [0.0, 0.0]), "robots[0].base.xyz", "3 numbers"),
    ("unknown key", lambda d: d["robots"][1].__setitem__("colour", "red"), "robots[1]", "unknown key"),
    (
        "broken URDF path",
        lambda d: d["robots"][0].__setitem__("urdf", "arms/missing.urdf"),
        "robots[0].urdf",
        "not found",
    ),
    (
        "unknown builtin arm",
        lambda d: d["robots"][0].__setitem__("urdf", "builtin:octopus"),
        "robots[0].urdf",
        "builtin:pen",
    ),
    ("rest outside limits", lambda d: d["robots"][0]["rest"].__setitem__(3, 0.5), "robots[0].rest", "joint4"),
    ("unknown task type", lambda d: d["tasks"][2].__setitem__("type", "weld"), "tasks[2].type", "stipple"),
    ("non-number", lambda d: d["tasks"][0].__setitem__("point", [0.1, "x"]), "tasks[0].point", "numbers"),
    ("duplicate task", lambda d: d["tasks"][1].__setitem__("name", d["tasks"][0]["name"]), "tasks", "used twice"),
    ("too many robots", lambda d: d["robots"].extend([d["robots"][0]] * 3), "robots", "at most 4"),
    (
        "bad velocity scale",
        lambda d: d["robots"][0].__setitem__("velocity_scale", 2),
        "robots[0].velocity_scale",
        "(0, 1]",
    ),
    ("clearance out of range", lambda d: d.__setitem__("clearance_mm", -1), "clearance_mm", "from 0 to 50"),
    ("clearance not a number", lambda d: d.__setitem__("clearance_mm", "5mm"), "clearance_mm", "a number"),
]


@pytest.mark.parametrize("label,mutate,field,reason", BAD, ids=[b[0] for b in BAD])
def test_bad_scenarios_name_file_field_and_reason(tmp_path, label, mutate, field, reason):
    path = _write(tmp_path, _mutate(mutate))
    with pytest.raises(ScenarioError) as e:
        scenario.load(path)
    msg = str(e.value)
    assert path in msg and field in msg and reason in msg, msg


def test_invalid_yaml(tmp_path):
    path = _write(tmp_path, "robots: [unclosed\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        scenario.load(path)


def test_broken_urdf_file(tmp_path):
    (tmp_path / "bad.urdf").write_text("<robot name='x'><link name='a'>")
    d = _mutate(lambda d: d["robots"][0].__setitem__("urdf", "bad.urdf"))
    with pytest.raises(ScenarioError, match=r"robots\[0\]\.urdf.*not well-formed"):
        scenario.load(_write(tmp_path, d))


def test_unknown_object_in_pick_place(tmp_path):
    with open(scenario.resolve("bin-2")) as f:
        d = yaml.safe_load(f)
    d["tasks"][0]["object"] = "mug"
    with pytest.raises(ScenarioError, match=r"tasks\[0\]\.object.*cube-0"):
        scenario.load(_write(tmp_path, d))


def test_json_and_third_party_urdf(tmp_path, erd_panda_urdf):
    import json

    d = _grid2_data()
    for r in d["robots"]:
        r["urdf"] = erd_panda_urdf
        r["tcp_link"] = "panda_hand_tcp"
        r["rest"] = r["rest"] + [0.02]
    d["tasks"] = d["tasks"][:2]
    p = tmp_path / "panda.json"
    p.write_text(json.dumps(d))
    sc = scenario.load(str(p))
    assert sc.scene.arms[0].model.dof == 8 and isinstance(sc.tasks[0], Stipple)


def test_cli_scenarios_lists_counts():
    r = cli("scenarios")
    assert r.returncode == 0
    line = next(l for l in r.stdout.splitlines() if l.startswith("grid-4"))
    assert line.split()[1:3] == ["4", "16"]


def test_cli_check_reports_reachability():
    r = cli("check", "grid-4")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "ok: every task reachable" in r.stdout
    row = next(l for l in r.stdout.splitlines() if l.startswith("dot-00"))
    assert row.split()[1:] == ["yes", "-", "-", "-"]


@pytest.mark.parametrize("label,mutate,field,reason", BAD[:5], ids=[b[0] for b in BAD[:5]])
def test_cli_check_bad_file_one_clear_line(tmp_path, label, mutate, field, reason):
    path = _write(tmp_path, _mutate(mutate))
    r = cli("check", path)
    assert r.returncode == 2
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and field in lines[0], r.stderr


def test_cli_check_unreachable_task_exits_nonzero(tmp_path):
    d = _mutate(lambda d: d["tasks"].append({"type": "stipple", "name": "off-table", "point": [0.0, 1.7]}))
    r = cli("check", _write(tmp_path, d))
    assert r.returncode == 1
    assert "task 'off-table' is reachable by no robot" in r.stdout


def test_precedence_field_is_read_and_checked():
    import yaml as _yaml

    from core.io.scenario import from_dict, resolve
    from core.model.errors import ScenarioError as _SE

    with open(resolve("grid-2")) as f:
        data = _yaml.safe_load(f)
    data["precedence"] = [["dot-03", "dot-00"]]
    sc = from_dict(data)
    assert sc.precedence == ((3, 0),)
    data["precedence"] = [["dot-03", "dot-99"]]
    with pytest.raises(_SE, match=r"precedence\[0\].*dot-99"):
        from_dict(data)


def test_a_missing_collision_mesh_is_an_error_naming_robot_link_and_file(tmp_path):
    urdf = os.path.join(ROOT, "tests", "data", "missing_mesh_arm.urdf")
    d = _mutate(lambda d: d["robots"][0].update(urdf=urdf))
    for cmd in ("check", "solve"):
        r = cli(cmd, _write(tmp_path, d), *(["--out", str(tmp_path / "o")] if cmd == "solve" else []))
        assert r.returncode == 2, r.stdout + r.stderr
        err = r.stderr.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error:")
        assert "robot 'left'" in err[0] and "link 'link3'" in err[0] and "link3_collision.stl" in err[0]
        assert "Unable to resolve" not in r.stderr + r.stdout  # yourdfpy's own warning stays quiet


def test_a_precedence_cycle_is_named(tmp_path):
    d = _mutate(lambda d: d.update(precedence=[["dot-00", "dot-01"], ["dot-01", "dot-00"]]))
    for cmd in ("check", "solve"):
        r = cli(cmd, _write(tmp_path, d), *(["--out", str(tmp_path / "o")] if cmd == "solve" else []))
        assert r.returncode == 2
        assert "precedence" in r.stderr and "dot-00 before dot-01 before dot-00" in r.stderr, r.stderr
    from core.io.scenario import precedence_cycle
    assert precedence_cycle([(0, 1), (1, 2)], 3) == []
    assert precedence_cycle([(0, 1), (1, 2), (2, 1)], 3) == [1, 2, 1]


def test_joint_limits_come_from_the_scenario_with_defaults_for_the_rest(tmp_path, erd_ur5_urdf):
    from core.io.scenario import from_dict
    from core.model.errors import ScenarioError as _SE
    from core.model.limits import DEFAULT_SECONDS_TO_FULL_ACCELERATION, DEFAULT_SECONDS_TO_FULL_SPEED

    sc = from_dict(_mutate(lambda d: None))
    arm = sc.scene.arms[0]  # built-in: the datasheet
    assert list(arm.acceleration_limits) == [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]
    assert arm.jerk_limits[1] == 3750.0 and arm.limits.sources[0] == ("joint_limits.yaml",) * 3
    d = _mutate(lambda d: d["robots"][0].update(velocity_scale=0.5, joint_limits={
        "joint2": {"max_acceleration": 3.0, "has_jerk_limits": False, "max_jerk": 1.0}}))
    arm = from_dict(d).scene.arms[0]
    assert arm.acceleration_limits[1] == 1.5 and arm.velocity_limits[1] == 2.175 * 0.5
    assert arm.jerk_limits[1] == pytest.approx(3.0 / DEFAULT_SECONDS_TO_FULL_ACCELERATION * 0.5)  # flag off: default
    assert arm.limits.sources[1] == ("urdf", "scenario", "default")
    # a limits file beside the scenario, MoveIt's format
    (tmp_path / "limits.yaml").write_text("joint_limits:\n  joint1: {max_velocity: 1.0, max_jerk: 100}\n")
    d = _mutate(lambda d: d["robots"][0].update(joint_limits="limits.yaml"))
    arm = from_dict(d, source=_write(tmp_path, d)).scene.arms[0]
    assert arm.velocity_limits[0] == 1.0 and arm.jerk_limits[0] == 100.0
    assert arm.acceleration_limits[0] == pytest.approx(1.0 / DEFAULT_SECONDS_TO_FULL_SPEED)
    for bad, what in (({"joint9": {"max_jerk": 1}}, "no joint 'joint9'"), ({"joint1": {"max_jerk": -1}}, "positive"),
                      ({"joint1": {"max_speed": 1}}, "unknown key")):
        with pytest.raises(_SE, match=r"robots\[0\]\.joint_limits.*" + what):
            from_dict(_mutate(lambda d, bad=bad: d["robots"][0].update(joint_limits=bad)))
    # a third-party arm without limits: the documented defaults, from its URDF's velocities
    data = _mutate(lambda d: None)
    data["robots"] = [{"name": "ur", "urdf": erd_ur5_urdf, "base": {"xyz": [0, 0, 0]}, "rest": [0.0] * 6,
                       "tcp_link": "tool0"}]
    data["tasks"] = data["tasks"][:1]
    ur = from_dict(data).scene.arms[0]
    np.testing.assert_allclose(ur.acceleration_limits, ur.model.velocity / DEFAULT_SECONDS_TO_FULL_SPEED)
    assert ur.limits.sources[0] == ("urdf", "default", "default")


def test_the_clearance_comes_from_the_caller_the_file_or_the_default(tmp_path):
    from core.model.contacts import DEFAULT_CLEARANCE_M

    sc = scenario.load(_write(tmp_path, _grid2_data()))
    assert sc.clearance_m is None and sc.clearance() == DEFAULT_CLEARANCE_M and sc.clearance(0.0) == 0.0
    d = _grid2_data()
    d["clearance_mm"] = 8
    sc = scenario.load(_write(tmp_path, d))
    assert sc.clearance() == pytest.approx(0.008) and sc.clearance(0.002) == pytest.approx(0.002)
    with pytest.raises(CoreError, match="from 0 to 50 mm"):
        sc.clearance(0.2)
