"""Editing scenarios as data (what the app's editor does) and stippling pictures into dots.
Every edited scenario must still pass `from_dict`, and be planned like a hand-written one."""
import numpy as np
import pytest
import yaml
from PIL import Image, ImageDraw

from core.io import authoring as au
from core.io.scenario import from_dict, resolve
from core.io.stipple import darkness, fit, stipple, word_image
from core.planning.reachability import analyse


def data_of(name):
    with open(resolve(name)) as f:
        return yaml.safe_load(f)


def test_arm_count_and_placement_round_trip():
    d = data_of("grid-2")
    assert [r["name"] for r in au.arm_rows(d)] == ["left", "right"]
    for n in (1, 3, 4):
        e = au.with_arm_count(d, n)
        sc = from_dict(e)
        assert len(sc.scene.arms) == n and sc.scene.arms[0].name == "left"
        # rests fold away from the table centre, and do not collide with each other
        assert analyse(sc).rest_conflicts == []
    assert d["robots"][0]["base"]["xyz"] == [-0.4, 0.0, 0.0]  # the input is never modified
    rows = au.arm_rows(d)
    rows[1]["velocity_scale"] = 0.5
    rows[1]["x"] = 0.5
    sc = from_dict(au.with_arms(d, rows))
    assert sc.scene.arms[1].velocity_scale == 0.5 and sc.scene.arms[1].base[0, 3] == 0.5
    with pytest.raises(ValueError):
        au.with_arm_count(d, 5)


def test_dots_replace_the_tasks_and_keep_their_order():
    d = data_of("bin-2")
    pts = np.array([[0.0, 0.3], [0.1, 0.35], [-0.1, 0.25]])
    e = au.with_dots(d, pts)
    sc = from_dict(e)
    assert [t.name for t in sc.tasks] == ["dot-00", "dot-01", "dot-02"] and "objects" not in e
    np.testing.assert_allclose(au.stipple_points(e), pts)
    np.testing.assert_allclose(sc.tasks[1].point, [0.1, 0.35, 0.0])


def test_object_count_grows_inside_the_bins():
    d = data_of("bin-2")
    rows = au.object_rows(d)
    assert len(rows) == 6 and rows[0]["object"] == "cube-0"
    e = au.with_object_count(d, 8)
    sc = from_dict(e)
    assert len(sc.tasks) == 8 and len(sc.scene.objects) == 8
    starts = np.array([o.pose[:2, 3] for o in sc.scene.objects])
    goals = np.array([t.goal[:2, 3] for t in sc.tasks])
    spots = np.vstack([starts, goals])
    d2 = np.linalg.norm(spots[:, None] - spots[None], axis=-1) + np.eye(len(spots))
    assert d2.min() >= 0.08  # no two cubes (or goals) overlap
    assert len(au.with_object_count(d, 2)["tasks"]) == 2


def test_stipple_follows_the_ink():
    img = Image.new("L", (100, 100), 255)
    ImageDraw.Draw(img).rectangle([0, 0, 49, 99], fill=0)  # left half black
    pts = stipple(darkness(img), 40, seed=1)
    assert pts.shape == (40, 2) and np.all(pts[:, 0] < 0.52) and np.all((pts >= 0) & (pts <= 1))
    gaps = np.linalg.norm(pts[:, None] - pts[None], axis=-1) + np.eye(40)
    assert gaps.min() > 0.03  # Lloyd spreads the dots out
    np.testing.assert_array_equal(pts, stipple(darkness(img), 40, seed=1))
    table = fit(pts, (0.0, 0.3), 0.3, 1.0)
    assert np.all(np.abs(table[:, 0]) <= 0.15 + 1e-9) and np.all(np.abs(table[:, 1] - 0.3) <= 0.15 + 1e-9)


def test_word_and_blank_pictures():
    pts = stipple(darkness(word_image("HI")), 25)
    assert pts.shape == (25, 2)
    with pytest.raises(ValueError, match="blank"):
        stipple(np.zeros((10, 10)), 5)
    with pytest.raises(ValueError, match="letter"):
        word_image("  ")
