"""The Streamlit app driven with streamlit.testing: pick a scenario, run a short search, see
the result and the downloads."""
import os

from streamlit.testing.v1 import AppTest

from .conftest import ROOT

APP = os.path.join(ROOT, "app", "main.py")


def test_app_loads_with_the_default_scenario():
    at = AppTest.from_file(APP, default_timeout=60).run()
    assert not at.exception
    assert at.title[0].value == "Multi-arm task planner"
    assert at.sidebar.selectbox(key="scenario").value == "grid-2"
    assert any("grid-2" in m.value for m in at.markdown)


def test_run_a_greedy_search_and_get_the_downloads():
    at = AppTest.from_file(APP, default_timeout=120).run()
    at.sidebar.radio(key="method").set_value("greedy")
    at.sidebar.slider(key="time_limit").set_value(5)
    at.sidebar.button(key="run").click().run()
    job = at.session_state["job"]
    job.wait(300)
    assert job.error == "" and job.result is not None
    at.run()
    assert not at.exception
    assert any(s.value.startswith("verified") for s in at.success)
    labels = [b.label for b in at.get("download_button")]
    assert "Download trajectories.csv" in labels and "Download summary.json" in labels
