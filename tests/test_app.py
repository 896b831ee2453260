"""The Streamlit app driven with streamlit.testing: the default problem, editing it (clicks on
the top view, arms, dots from a word), bad input kept off the problem, a short search with
its result, animation and downloads. The real-browser test is test_browser.py."""
import os

import numpy as np
import pytest
import yaml
from streamlit.testing.v1 import AppTest

from app.editor import apply_selection, parse_upload
from app.views import table_view
from core.io import authoring as au
from core.io.scenario import from_dict, resolve

from .conftest import ROOT

APP = os.path.join(ROOT, "app", "main.py")


def data_of(name):
    with open(resolve(name)) as f:
        return yaml.safe_load(f)


def fresh() -> AppTest:
    at = AppTest.from_file(APP, default_timeout=120).run()
    assert not at.exception
    return at


def test_app_loads_with_the_default_scenario():
    at = fresh()
    assert at.title[0].value == "Multi-arm task planner"
    assert at.sidebar.selectbox(key="scenario").value == "grid-2"
    assert "grid-2" in at.expander[0].label and "16 dots, 2 arms" in at.expander[0].label
    assert at.session_state["problem"]["name"] == "grid-2"
    assert not at.warning  # every dot of grid-2 is reachable
    at.sidebar.selectbox(key="scenario").set_value("bin-2").run()
    assert "6 objects to move" in at.expander[0].label
    assert at.selectbox(key="click_target").options[0] == "start of cube-0"


def test_clicks_on_the_top_view_add_delete_and_place():
    d = data_of("grid-2")
    meta = table_view(from_dict(d), clickable=True).layout.meta
    grid, dots = meta["grid"], meta["dots"]
    added = apply_selection(d, "adds a dot", [{"curve_number": grid, "x": 0.3, "y": 0.6}], meta)
    assert len(added["tasks"]) == 17 and added["tasks"][-1]["point"] == [0.3, 0.6]
    # a click on an existing spot, or a box selection while adding, changes nothing
    assert apply_selection(d, "adds a dot", [{"curve_number": grid, "x": -0.15, "y": 0.15}], meta) is None
    assert apply_selection(d, "adds a dot", [{"curve_number": grid, "x": 0, "y": 0}] * 2, meta) is None
    gone = apply_selection(d, "deletes dots", [{"curve_number": dots, "customdata": 0, "x": -0.15, "y": 0.15},
                                               {"curve_number": dots, "customdata": 5, "x": -0.05, "y": 0.25}], meta)
    assert len(gone["tasks"]) == 14 and [-0.15, 0.15] not in [t["point"] for t in gone["tasks"]]
    b = data_of("bin-2")
    bmeta = table_view(from_dict(b), clickable=True).layout.meta
    moved = apply_selection(b, "goal of cube-2", [{"curve_number": bmeta["grid"], "x": 0.1, "y": 0.05}], bmeta)
    assert au.object_rows(moved)[2]["goal_x"] == 0.1 and au.object_rows(moved)[2]["goal_y"] == 0.05


def with_dots(points) -> tuple[AppTest, dict]:
    """The app with the default arms and these dots (N, 2) set up, as the editor sets them."""
    at = fresh()
    d = au.with_dots(at.session_state["problem"], np.asarray(points, dtype=float))
    at.session_state["problem"] = d
    at.session_state["rev"] += 1
    at.run()
    return at, d


FIVE = [[-0.15, 0.15], [0.15, 0.15], [-0.05, 0.35], [0.05, 0.25], [0.15, 0.45]]
"""Five of grid-2's spots, spread between the arms: a problem the search does not exhaust at once."""


def with_an_unreachable_dot() -> tuple[AppTest, dict]:
    """The app with two dots set up, the second 1.5 m out (no arm reaches it)."""
    return with_dots([[0.0, 0.3], [0.0, 1.5]])


def test_unreachable_dots_are_named_before_the_search():
    at, _ = with_an_unreachable_dot()
    warning = " ".join(w.value for w in at.warning)
    assert "No arm can reach" in warning and "dot-01" in warning and "dot-00" not in warning
    assert "left:" in warning and "right:" in warning  # the reason, per arm


def test_arms_and_dots_from_a_word():
    at = fresh()
    rev = at.session_state["rev"]
    at.number_input(key=f"n-arms-{rev}").set_value(3).run()
    assert not at.exception and "3 arms" in at.expander[0].label
    assert len(from_dict(at.session_state["problem"]).scene.arms) == 3
    at.text_input(key="picture_word").set_value("AB")
    at.number_input(key="picture_n").set_value(24)
    at.button(key="picture_go").click().run()
    assert not at.exception and "24 dots" in at.expander[0].label


def test_strokes_load_draw_delete_and_come_from_text():
    at = fresh()
    at.sidebar.selectbox(key="scenario").set_value("strokes-2").run()
    assert not at.exception and "10 strokes" in at.expander[0].label
    assert not at.warning  # every stroke of strokes-2 is drawn whole by some arm
    # strokes made from text are added to the dots of grid-2
    at.sidebar.selectbox(key="scenario").set_value("grid-2").run()
    at.text_input(key="strokes_text").set_value("HI")
    at.button(key="strokes_go").click().run()
    assert not at.exception and "16 dots, 4 strokes" in at.expander[0].label
    n = len(at.session_state["problem"]["strokes"])
    assert n == 4  # H: three lines, I: one
    # a stroke clicked on the top view while deleting goes; the dots stay
    d = at.session_state["problem"]
    meta = table_view(from_dict(d), clickable=True).layout.meta
    trace = next(int(k) for k, name in meta["strokes"].items() if name == "stroke-1")
    gone = apply_selection(d, "deletes dots and strokes", [{"curve_number": trace, "x": 0, "y": 0}], meta)
    assert len(gone["strokes"]) == n - 1 and len(au.stipple_points(gone)) == 16
    # with long strokes cut, a click on a piece deletes the stroke it is a piece of
    w = data_of("svg-2")
    wmeta = table_view(from_dict(w), clickable=True).layout.meta
    piece = next(int(k) for k, name in wmeta["strokes"].items() if name == "stroke-0.2")
    cut = apply_selection(w, "deletes dots and strokes", [{"curve_number": piece, "x": 0, "y": 0}], wmeta)
    assert len(cut["strokes"]) == 2 and w["strokes"][0] not in cut["strokes"]  # the wave, whole, is gone
    # a drawn stroke that crosses itself is a message, and nothing changes
    at.radio(key="click_mode").set_value("adds a stroke point").run()
    at.session_state["pen_points"] = [[0.0, 0.3], [0.1, 0.3], [0.1, 0.4], [0.05, 0.2]]
    at.run()
    at.button(key="stroke-finish").click().run()
    assert not at.exception and any("crosses itself" in e.value for e in at.error)
    assert len(at.session_state["problem"]["strokes"]) == n


def test_bad_uploads_give_a_message_and_lose_nothing():
    data, err = parse_upload("x.yaml", b"robots: [unclosed")
    assert data is None and "x.yaml is not valid YAML" in err
    data, err = parse_upload("x.json", b"[1, 2]")
    assert data is None and "expected a mapping" in err
    at = fresh()
    before = at.session_state["problem"]
    at.text_input(key="picture_word").set_value("   ")
    at.button(key="picture_go").click().run()
    assert not at.exception
    assert any("No dots made: type at least one letter" in e.value for e in at.error)
    assert at.session_state["problem"] == before


def test_run_a_greedy_search_and_get_the_result():
    at, _ = with_dots(FIVE)
    at.sidebar.radio(key="method").set_value("greedy")
    at.sidebar.slider(key="time_limit").set_value(5)
    at.sidebar.radio(key="order").set_value("free")
    at.sidebar.number_input(key="pose_options").set_value(2)
    at.sidebar.number_input(key="clearance_mm").set_value(8.0)
    at.sidebar.button(key="run").click().run()
    job = at.session_state["job"]
    job.wait(300)
    assert job.error == "" and job.result is not None
    assert job.settings.serial is False and job.settings.pose_options == 2  # the sidebar's choices reach solve
    assert job.result.clearance_m == pytest.approx(0.008)
    at.run()
    assert not at.exception
    assert any(s.value.startswith("verified") and "8 mm clear" in s.value for s in at.success)
    assert any(e.label == "How close the arms come" for e in at.expander)
    near = next(d.value for d in at.dataframe if "closest [mm]" in d.value.columns)
    assert set(near["pairs"]) >= {"arm-arm", "arm-obstacle"} and (near["closest [mm]"].dropna() >= 8.0 - 0.01).all()
    labels = [b.label for b in at.get("download_button")]
    for name in ("trajectories.csv", "tasks.csv", "summary.json", "animation.html"):
        assert f"Download {name}" in labels
    html = at.session_state["result_view"]["animation.html"]
    assert "MeshCat.Viewer" in html
    frames = at.get("iframe")  # the animation is embedded as one self-contained page
    assert len(frames) == 1 and frames[0].proto.srcdoc == html
    assert at.dataframe[-1].value.iloc[0]["method"] == "greedy"  # the runs-of-this-session table
    # the result run with delays: through the plan graph nobody collides (by the clock they may)
    assert "Download schedule.json" in labels
    at.number_input(key="delay_seed").set_value(3)
    at.button(key="delay_go").click().run()
    assert not at.exception
    assert any(s.value == "By the plan graph: no collision" for s in at.success), [s.value for s in at.success]
    assert any(m.label == "makespan reached" for m in at.metric)
    assert len([c for c in at.get("plotly_chart")]) >= 4


def test_a_failed_run_says_why_and_keeps_the_problem():
    at, d = with_an_unreachable_dot()
    at.sidebar.radio(key="method").set_value("greedy")
    at.sidebar.button(key="run").click().run()
    at.session_state["job"].wait(300)
    at.run()
    assert not at.exception
    message = " ".join(e.value for e in at.error)
    assert "dot-01" in message and "Traceback" not in message
    assert at.session_state["problem"] == d  # what was set up survives


def test_stop_ends_the_search_and_keeps_the_best():
    at, _ = with_dots(FIVE)
    at.sidebar.slider(key="time_limit").set_value(300)
    at.sidebar.button(key="run").click().run()
    job = at.session_state["job"]
    import time

    deadline = time.time() + 240
    while not job.log and time.time() < deadline:
        time.sleep(0.5)
    at.sidebar.button(key="stop").click().run()
    job.wait(240)
    assert not job.running and job.result is not None and job.result.plan is not None
    assert job.result.seconds < 200 and job.result.stopped == "stopped"
    at.run()
    assert any(s.value.startswith("verified") for s in at.success)


def _try_problem(data: dict, folder: str):
    """A tiny page that offers `data` to the editor as an uploaded problem would be."""
    import streamlit as st

    from app.editor import set_problem

    if not set_problem(data, folder):
        st.error(st.session_state["edit_error"])


def test_a_missing_mesh_or_a_precedence_cycle_is_a_message_in_the_app(tmp_path):
    broken = data_of("grid-2")
    broken["robots"][0]["urdf"] = os.path.join(ROOT, "tests", "data", "missing_mesh_arm.urdf")
    cyclic = data_of("grid-2")
    cyclic["precedence"] = [["dot-00", "dot-01"], ["dot-01", "dot-00"]]
    for data, words in ((broken, ("robot 'left'", "link 'link3'", "link3_collision.stl")),
                        (cyclic, ("precedence", "dot-00 before dot-01 before dot-00"))):
        at = AppTest.from_function(_try_problem, kwargs={"data": data, "folder": str(tmp_path)}, default_timeout=60)
        at.run()
        assert not at.exception and at.error, "no message"
        assert all(w in at.error[0].value for w in words), at.error[0].value
