import importlib.util
import os
from collections import Counter

import numpy as np

from core.collision.checker import CollisionChecker, WorldBatch
from core.model.robot_model import RobotModel
from core.model.scene import Arm, Scene

from .conftest import ROOT


def _module(path):
    spec = importlib.util.spec_from_file_location("gen", os.path.join(ROOT, path))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_committed_arm_files_match_their_generator():
    gen = _module("assets/arm/make_arm.py")
    for tool in gen.TOOLS:
        with open(os.path.join(ROOT, "assets", "arm", f"{tool}_arm.urdf")) as f:
            assert f.read() == gen.urdf_text(tool)
        with open(os.path.join(ROOT, "assets", "arm", f"{tool}_arm.srdf")) as f:
            assert f.read() == gen.srdf_text()


def test_committed_scenarios_match_their_generator(tmp_path):
    import yaml

    gen = _module("assets/scenarios/make_scenarios.py")
    for name, data in gen.scenarios().items():
        with open(os.path.join(ROOT, "assets", "scenarios", f"{name}.yaml")) as f:
            assert yaml.safe_load(f) == yaml.safe_load(yaml.safe_dump(data))


def test_disabled_self_pairs_are_exactly_the_always_touching_ones():
    """MoveIt-style: a non-adjacent pair is disabled only if it touches in every sample, and
    no pair left enabled touches in most samples."""
    gen = _module("assets/arm/make_arm.py")
    for tool in gen.TOOLS:
        full = RobotModel.from_urdf(os.path.join(ROOT, "assets", "arm", f"{tool}_arm.urdf"))  # sibling SRDF
        # a model without the SRDF: only adjacency filtering
        bare = RobotModel.from_urdf(os.path.join(ROOT, "assets", "arm", f"{tool}_arm.urdf"),
                                    srdf_path=os.path.join(ROOT, "tests", "data", "empty.srdf"))
        checker = CollisionChecker(Scene((Arm("a", bare, np.eye(4), np.zeros(7), 0),)))
        q = np.random.default_rng(0).uniform(bare.lower, bare.upper, (1500, 7))
        freq = Counter((c.a, c.b) for c in checker.contacts(WorldBatch((q,))))
        always = {tuple(sorted((f"a:{x}", f"a:{y}"))) for x, y in gen.ALWAYS_TOUCHING}
        for pair, n in freq.items():
            if tuple(sorted(pair)) in always:
                assert n == len(q)
            else:
                assert n < 0.5 * len(q), (pair, n)
        assert len(full.disabled_pairs) > len(bare.disabled_pairs)
