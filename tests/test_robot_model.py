import os

import numpy as np
import pytest
import yourdfpy

from core.io.scenario import ARM_DIR
from core.model.errors import URDFError
from core.model.robot_model import RobotModel

OWN_ARMS = [os.path.join(ARM_DIR, "pen_arm.urdf"), os.path.join(ARM_DIR, "gripper_arm.urdf")]


def _compare_with_yourdfpy(path, n=40, seed=0):
    model = RobotModel.from_urdf(path)
    urdf = yourdfpy.URDF.load(path)
    assert tuple(urdf.actuated_joint_names) == model.joint_names
    rng = np.random.default_rng(seed)
    q = rng.uniform(model.lower, model.upper, (n, model.dof))
    poses = model.fk(q)
    worst = 0.0
    for k in range(n):
        urdf.update_cfg(q[k])
        for i, link in enumerate(model.link_names):
            worst = max(worst, np.abs(urdf.get_transform(link, urdf.base_link) - poses[k, i]).max())
    return worst


@pytest.mark.parametrize("path", OWN_ARMS)
@pytest.mark.parametrize("n", [40, 120])
def test_fk_matches_yourdfpy_on_own_arms(path, n):
    assert _compare_with_yourdfpy(path, n=n) < 1e-9


@pytest.mark.parametrize("n", [40, 120])
def test_fk_matches_yourdfpy_on_real_panda(erd_panda_urdf, n):
    # has a mimic finger joint and package:// mesh paths
    assert _compare_with_yourdfpy(erd_panda_urdf, n=n) < 1e-9


def test_fk_matches_yourdfpy_on_real_ur5(erd_ur5_urdf):
    assert _compare_with_yourdfpy(erd_ur5_urdf) < 1e-9


def test_fk_batch_shapes_and_base():
    model = RobotModel.from_urdf(OWN_ARMS[0])
    q = np.zeros((3, 5, model.dof))
    base = np.eye(4)
    base[:3, 3] = (1.0, 2.0, 3.0)
    P = model.fk(q, base)
    assert P.shape == (3, 5, len(model.link_names), 4, 4)
    np.testing.assert_allclose(P[..., 0, :3, 3], np.broadcast_to([1.0, 2.0, 3.0], (3, 5, 3)))
    with pytest.raises(ValueError, match="expects 7 joint values"):
        model.fk(np.zeros(6))


def test_own_arm_has_panda_limits_and_tools():
    pen = RobotModel.from_urdf(OWN_ARMS[0])
    grip = RobotModel.from_urdf(OWN_ARMS[1])
    assert pen.dof == grip.dof == 7
    np.testing.assert_allclose(pen.upper[:4], [2.8973, 1.7628, 2.8973, -0.0698])
    np.testing.assert_allclose(pen.velocity, [2.175] * 4 + [2.61] * 3)
    assert {s.kind for s in pen.shapes + grip.shapes} <= {"cylinder", "sphere", "box"}
    assert "left_finger" in grip.link_names and "left_finger" not in pen.link_names
    # the sibling SRDF is picked up
    i, j = pen.link_index("link5"), pen.link_index("link7")
    assert (min(i, j), max(i, j)) in pen.disabled_pairs


def test_jacobian_matches_finite_differences():
    model = RobotModel.from_urdf(OWN_ARMS[0])
    tcp = model.link_index("tcp")
    rng = np.random.default_rng(3)
    q = rng.uniform(model.lower, model.upper, (4, model.dof))
    J = model.jacobian(model.fk(q), tcp)
    eps = 1e-6
    for j in range(model.dof):
        dq = np.zeros(model.dof)
        dq[j] = eps
        p1 = model.fk(q + dq)[:, tcp, :3, 3]
        p0 = model.fk(q - dq)[:, tcp, :3, 3]
        np.testing.assert_allclose((p1 - p0) / (2 * eps), J[:, :3, j], atol=1e-6)


def test_real_panda_collision_geometry(erd_panda_urdf):
    model = RobotModel.from_urdf(erd_panda_urdf, srdf_path=erd_panda_urdf.replace("urdf/panda.urdf", "srdf/panda.srdf"))
    meshes = [s for s in model.shapes if s.kind == "convex"]
    assert len(meshes) >= 8  # link0..7 and the hand come as STL meshes
    for s in meshes:
        assert s.vertices.shape[1] == 3 and len(s.faces) > 10
        extent = np.ptp(s.vertices, axis=0)
        assert 0.02 < extent.max() < 0.4  # metres, so the mesh scale was read correctly


def test_missing_urdf(tmp_path):
    with pytest.raises(URDFError, match="not found"):
        RobotModel.from_urdf(tmp_path / "nope.urdf")


def test_malformed_urdf(tmp_path):
    p = tmp_path / "bad.urdf"
    p.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(URDFError, match="cannot parse"):
        RobotModel.from_urdf(p)


def test_missing_mesh_names_the_link(tmp_path):
    p = tmp_path / "m.urdf"
    p.write_text(
        "<robot name='x'><link name='a'><collision><geometry><mesh filename='missing.stl'/></geometry>"
        "</collision></link></robot>"
    )
    with pytest.raises(URDFError, match="link 'a'.*missing.stl"):
        RobotModel.from_urdf(p)


def test_unsupported_joint_type(tmp_path):
    p = tmp_path / "f.urdf"
    p.write_text(
        "<robot name='x'><link name='a'/><link name='b'/>"
        "<joint name='j' type='floating'><parent link='a'/><child link='b'/></joint></robot>"
    )
    with pytest.raises(URDFError):
        RobotModel.from_urdf(p)


def test_custom_filename_handler(tmp_path, erd_panda_urdf):
    calls = []

    def handler(fname):
        calls.append(fname)
        import yourdfpy

        return yourdfpy.filename_handler_magic(fname, dir=os.path.dirname(erd_panda_urdf))

    RobotModel.from_urdf(erd_panda_urdf, filename_handler=handler)
    assert calls and all(c.startswith("package://") for c in calls)


def _geometry_displacement(model, q0, q1):
    """(S,) worst displacement of any collision geometry between q0 and q1 (S, n): centre
    shift plus bounding radius times rotation angle, per shape, worst shape."""
    from core.model.collision_shapes import bounding_radius

    P0, P1 = model.fk(q0), model.fk(q1)
    worst = np.zeros(len(q0))
    for sh in model.shapes:
        c = sh.origin[:3, 3]
        a = (P0[:, sh.link, :3, :3] @ c) + P0[:, sh.link, :3, 3]
        b = (P1[:, sh.link, :3, :3] @ c) + P1[:, sh.link, :3, 3]
        tr = np.einsum("sij,sij->s", P0[:, sh.link, :3, :3], P1[:, sh.link, :3, :3])
        ang = np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))
        worst = np.maximum(worst, np.linalg.norm(b - a, axis=1) + bounding_radius(sh) * ang)
    return worst


def _small_steps(model, rng, n):
    """n random configurations, and steps of 1e-5 rad: each joint alone, then three random
    directions."""
    q = rng.uniform(model.lower, model.upper, (n, model.dof))
    steps = [np.eye(model.dof)[j] for j in range(model.dof)] + [rng.normal(size=model.dof) for _ in range(3)]
    return q, [1e-5 * dq / np.abs(dq).max() for dq in steps]


@pytest.mark.parametrize("which", ["pen", "gripper", "panda", "ur5"])
def test_lever_arms_bound_how_far_the_geometry_moves(which, erd_panda_urdf, erd_ur5_urdf):
    """`lever_arms` is estimated from 514 configurations times 1.05; the motion checks rely
    on it as an upper bound. Checked here on 20,000 other configurations and small steps in
    random directions (each joint alone and all together): the geometry never moves more
    than the bound says."""
    path = {"pen": OWN_ARMS[0], "gripper": OWN_ARMS[1], "panda": erd_panda_urdf, "ur5": erd_ur5_urdf}[which]
    model = RobotModel.from_urdf(path)
    lever = model.lever_arms
    q, steps = _small_steps(model, np.random.default_rng(2024), 20000)
    for dq in steps:
        moved = _geometry_displacement(model, q, q + dq)
        bound = np.abs(dq) @ lever
        assert moved.max() <= bound * (1 + 1e-6), (which, dq, moved.max(), bound)


@pytest.mark.parametrize("which", ["pen", "gripper", "panda", "ur5"])
def test_link_levers_bound_every_point_in_every_configuration(which, erd_panda_urdf, erd_ur5_urdf):
    """The certified checks rely on `link_levers` being a bound everywhere, not a sample: it
    is computed from the joint offsets, and checked here against 5,000 random configurations
    and small steps (each joint alone and all together), per link."""
    path = {"pen": OWN_ARMS[0], "gripper": OWN_ARMS[1], "panda": erd_panda_urdf, "ur5": erd_ur5_urdf}[which]
    from core.model.collision_shapes import bounding_radius

    model = RobotModel.from_urdf(path)
    L = model.link_levers
    assert L.shape == (model.dof, len(model.link_names)) and np.all(L >= 0)
    q, steps = _small_steps(model, np.random.default_rng(7), 5000)
    for dq in steps:
        P0, P1 = model.fk(q), model.fk(q + dq)
        for sh in model.shapes:
            c = sh.origin[:3, 3]
            a = P0[:, sh.link, :3, :3] @ c + P0[:, sh.link, :3, 3]
            b = P1[:, sh.link, :3, :3] @ c + P1[:, sh.link, :3, 3]
            A = np.swapaxes(P0[:, sh.link, :3, :3], 1, 2) @ P1[:, sh.link, :3, :3]
            S = A - np.swapaxes(A, 1, 2)  # 2 sin(angle) times the axis' skew matrix: exact for small angles
            ang = np.arcsin(np.clip(np.linalg.norm(np.stack([S[:, 2, 1], S[:, 0, 2], S[:, 1, 0]], 1), axis=1) / 2,
                                    0.0, 1.0))
            moved = np.linalg.norm(b - a, axis=1) + bounding_radius(sh) * ang
            assert moved.max() <= np.abs(dq) @ L[:, sh.link] * (1 + 1e-6) + 1e-12, (which, sh.link)
