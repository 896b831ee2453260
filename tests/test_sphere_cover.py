import numpy as np
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from core.collision.sphere_cover import bounding_sphere, cover
from core.model.robot_model import RobotModel


def _covered(points, centres, radii):
    d = np.linalg.norm(points[:, None, :] - centres[None], axis=2)
    return np.any(d <= radii[None], axis=1)


def _in_cylinder(rng, r, length, n):
    a = rng.uniform(0, 2 * np.pi, n)
    rho = r * np.sqrt(rng.uniform(0, 1, n))
    rho[: n // 2] = r  # half on the mantle, the hardest part to cover
    z = rng.uniform(-length / 2, length / 2, n)
    z[:20] = length / 2
    return np.stack([rho * np.cos(a), rho * np.sin(a), z], axis=1)


@settings(max_examples=40, deadline=None)
@given(r=st.floats(0.005, 0.2), length=st.floats(0.001, 0.8))
def test_cylinder_cover_contains_cylinder(r, length):
    c, rad = cover("cylinder", (r, length))
    pts = _in_cylinder(np.random.default_rng(0), r, length, 2000)
    assert _covered(pts, c, rad).all()


@settings(max_examples=40, deadline=None)
@given(size=st.tuples(st.floats(0.002, 0.6), st.floats(0.002, 0.6), st.floats(0.002, 0.6)))
def test_box_cover_contains_box(size):
    c, rad = cover("box", size)
    rng = np.random.default_rng(1)
    h = np.array(size) / 2
    corners = np.array(np.meshgrid(*[[-1, 1]] * 3)).reshape(3, -1).T * h
    pts = np.vstack([rng.uniform(-h, h, (2000, 3)), corners])
    assert _covered(pts, c, rad).all()


def test_convex_cover_contains_real_meshes(erd_panda_urdf):
    model = RobotModel.from_urdf(erd_panda_urdf)
    rng = np.random.default_rng(2)
    for shape in model.shapes:
        if shape.kind != "convex":
            continue
        c, rad = cover("convex", (), shape.vertices)
        hull = trimesh.Trimesh(shape.vertices, shape.faces)
        surface = trimesh.sample.sample_surface(hull, 3000, seed=3)[0]
        inside = rng.uniform(hull.bounds[0], hull.bounds[1], (3000, 3))
        inside = inside[hull.contains(inside)]
        pts = np.vstack([surface, inside, shape.vertices])
        assert _covered(pts, c, rad).all(), model.link_names[shape.link]
        # and it is tighter than one sphere around the whole link
        assert len(rad) == 1 or rad.max() < bounding_sphere(c, rad)[1]


def test_bounding_sphere_contains_all():
    c = np.array([[0, 0, 0], [1, 0, 0], [0, 2, 0]], float)
    r = np.array([0.5, 0.1, 0.3])
    mid, R = bounding_sphere(c, r)
    assert np.all(np.linalg.norm(c - mid, axis=1) + r <= R + 1e-12)


@settings(max_examples=30, deadline=None)
@given(
    kind=st.sampled_from(["cylinder", "box"]), a=st.floats(0.005, 0.3), b=st.floats(0.005, 0.6), c=st.floats(0.005, 0.3)
)
def test_inner_spheres_lie_inside_the_shape(kind, a, b, c):
    from core.collision.sphere_cover import inner_radii

    size = (a, b) if kind == "cylinder" else (a, b, c)
    centres, _ = cover(kind, size)
    rho = inner_radii(kind, size, centres)
    rng = np.random.default_rng(5)
    for ctr, r in zip(centres, rho):
        d = rng.normal(size=(200, 3))
        pts = ctr + r * d / np.linalg.norm(d, axis=1, keepdims=True)  # on the inner sphere's surface
        if kind == "cylinder":
            inside = (np.hypot(pts[:, 0], pts[:, 1]) <= a + 1e-12) & (np.abs(pts[:, 2]) <= b / 2 + 1e-12)
        else:
            inside = np.all(np.abs(pts) <= np.array(size) / 2 + 1e-12, axis=1)
        assert inside.all()
