import os
import shutil
import socket
import sysconfig

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMIUM_ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"]
"""Debian's chromium, headless under Playwright, WebGL in software (meshcat's canvas)."""
ERD = os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix", "share", "example-robot-data", "robots")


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
