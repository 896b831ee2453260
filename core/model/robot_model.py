"""Arm kinematics and collision-shape data parsed once from a URDF, with batched compiled FK.

yourdfpy only parses here: its own FK (`update_cfg`) costs ~0.4 ms per configuration, so the
kinematic tree is flattened into arrays and evaluated for many configurations at once.
"""
from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property, partial

import numpy as np

from core.model.collision_shapes import CollisionShape, bounding_radius, shape_from_urdf, srdf_disabled_pairs
from core.model.errors import URDFError
from core.model.fk_kernel import FIXED, PRISMATIC, REVOLUTE, fk_tree
from core.model.lever_bounds import lever_column, sampled_lever_arms
from core.model.transforms import cross

FilenameHandler = Callable[[str], str]

_EYE4 = np.eye(4)


@dataclass(frozen=True)
class RobotModel:
    """Kinematic tree of one arm as flat arrays, plus its collision shapes.

    Links are stored in topological order (every parent before its children), link 0 is
    the URDF root. The base pose in the world belongs to the scene, not to the model.
    """

    name: str
    urdf_path: str
    joint_names: tuple[str, ...]
    """Actuated (non-mimic, non-fixed) joints, in URDF order: the configuration vector."""
    lower: np.ndarray
    """(n,) position lower limits [rad or m]."""
    upper: np.ndarray
    """(n,) position upper limits [rad or m]."""
    velocity: np.ndarray
    """(n,) velocity limits [rad/s or m/s] from the URDF."""
    link_names: tuple[str, ...]
    parent: np.ndarray
    """(L,) parent link index, -1 for the root."""
    joint_origin: np.ndarray
    """(L, 4, 4) origin of the joint that connects each link to its parent."""
    joint_axis: np.ndarray
    """(L, 3) unit axis of that joint, in the child frame."""
    joint_type: np.ndarray
    """(L,) 0 fixed, 1 revolute/continuous, 2 prismatic."""
    joint_source: np.ndarray
    """(L,) index into the configuration driving the joint (-1 for fixed)."""
    joint_multiplier: np.ndarray
    """(L,) mimic multiplier (1 for ordinary joints)."""
    joint_offset: np.ndarray
    """(L,) mimic offset."""
    shapes: tuple[CollisionShape, ...] = ()
    disabled_pairs: frozenset[tuple[int, int]] = field(default_factory=frozenset)
    """Link pairs (i < j) never checked for self-collision: adjacent links, links welded by
    fixed joints, and pairs disabled by an SRDF."""

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike,
        *,
        filename_handler: FilenameHandler | None = None,
        srdf_path: str | os.PathLike | None = None,
        load_collision: bool = True,
    ) -> RobotModel:
        """Parse a URDF (relative and `package://` mesh paths resolved by `filename_handler`,
        yourdfpy's "magic" handler by default).

        Self-collision pairs listed as `disable_collisions` in an SRDF are skipped; without
        `srdf_path`, a file with the URDF's name and the `.srdf` suffix beside it is used.
        """
        import yourdfpy

        path = os.fspath(path)
        if not os.path.isfile(path):
            raise URDFError(f"URDF file not found: {path}")
        if filename_handler is None:
            filename_handler = partial(yourdfpy.filename_handler_magic, dir=os.path.dirname(os.path.abspath(path)))
        try:  # yourdfpy silently "recovers" from broken XML; a broken file must be an error
            ET.parse(path)
        except ET.ParseError as exc:
            raise URDFError(f"cannot parse URDF {path}: not well-formed XML ({exc})") from exc
        try:
            urdf = yourdfpy.URDF.load(
                path, build_scene_graph=False, load_meshes=False, filename_handler=filename_handler
            )
        except Exception as exc:  # yourdfpy raises many types for bad XML
            raise URDFError(f"cannot parse URDF {path}: {exc}") from exc
        robot = urdf.robot
        if not robot.links:
            raise URDFError(f"URDF {path} has no links")

        joints_by_child = {j.child: j for j in robot.joints}
        link_set = {l.name for l in robot.links}
        for j in robot.joints:
            for end in (j.parent, j.child):
                if end not in link_set:
                    raise URDFError(f"URDF {path}: joint '{j.name}' refers to unknown link '{end}'")
            if j.type not in ("fixed", "revolute", "continuous", "prismatic"):
                raise URDFError(f"URDF {path}: joint '{j.name}' has unsupported type '{j.type}'")
        roots = [l.name for l in robot.links if l.name not in joints_by_child]
        if len(roots) != 1:
            raise URDFError(f"URDF {path}: expected one root link, found {roots}")

        children: dict[str, list[str]] = {}
        for j in robot.joints:
            children.setdefault(j.parent, []).append(j.child)
        order: list[str] = []
        stack = [roots[0]]
        while stack:
            name = stack.pop()
            order.append(name)
            stack.extend(reversed(children.get(name, [])))
        if len(order) != len(robot.links):
            raise URDFError(f"URDF {path}: links not connected to the root (or a cycle)")
        index = {name: i for i, name in enumerate(order)}

        actuated = [j for j in robot.joints if j.type != "fixed" and j.mimic is None]
        joint_names = tuple(j.name for j in actuated)
        qidx = {name: i for i, name in enumerate(joint_names)}
        lower, upper, velocity = [], [], []
        for j in actuated:
            lim = j.limit
            if j.type == "continuous":
                lo, hi = -np.pi, np.pi
            elif lim is None or lim.lower is None or lim.upper is None:
                raise URDFError(f"URDF {path}: joint '{j.name}' has no position limits")
            else:
                lo, hi = float(lim.lower), float(lim.upper)
            vel = None if lim is None else lim.velocity
            if vel is None or not vel > 0:
                raise URDFError(f"URDF {path}: joint '{j.name}' has no positive velocity limit")
            lower.append(lo)
            upper.append(hi)
            velocity.append(float(vel))

        L = len(order)
        parent = np.full(L, -1, dtype=np.int64)
        origin = np.tile(np.eye(4), (L, 1, 1))
        axis = np.zeros((L, 3))
        jtype = np.zeros(L, dtype=np.int64)
        source = np.full(L, -1, dtype=np.int64)
        mult = np.ones(L)
        offset = np.zeros(L)
        for name, i in index.items():
            j = joints_by_child.get(name)
            if j is None:
                continue
            parent[i] = index[j.parent]
            if j.origin is not None:
                origin[i] = np.asarray(j.origin, dtype=float)
            if j.type == "fixed":
                continue
            a = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
            axis[i] = a / np.linalg.norm(a)
            jtype[i] = PRISMATIC if j.type == "prismatic" else REVOLUTE
            if j.mimic is not None:
                if j.mimic.joint not in qidx:
                    raise URDFError(f"URDF {path}: joint '{j.name}' mimics unknown joint '{j.mimic.joint}'")
                source[i] = qidx[j.mimic.joint]
                mult[i] = 1.0 if j.mimic.multiplier is None else float(j.mimic.multiplier)
                offset[i] = 0.0 if j.mimic.offset is None else float(j.mimic.offset)
            else:
                source[i] = qidx[j.name]

        shapes: list[CollisionShape] = []
        if load_collision:
            for link in robot.links:
                for k, col in enumerate(link.collisions):
                    shapes.append(shape_from_urdf(path, link.name, k, index[link.name], col, filename_handler))

        disabled = set()
        for i in range(1, L):
            disabled.add((int(parent[i]), i))
        if srdf_path is None and os.path.isfile(os.path.splitext(path)[0] + ".srdf"):
            srdf_path = os.path.splitext(path)[0] + ".srdf"
        if srdf_path is not None:
            disabled |= srdf_disabled_pairs(os.fspath(srdf_path), index)
        disabled = _close_over_fixed_joints(disabled, parent, jtype)

        return cls(
            name=robot.name,
            urdf_path=os.path.abspath(path),
            joint_names=joint_names,
            lower=np.array(lower),
            upper=np.array(upper),
            velocity=np.array(velocity),
            link_names=tuple(order),
            parent=parent,
            joint_origin=origin,
            joint_axis=axis,
            joint_type=jtype,
            joint_source=source,
            joint_multiplier=mult,
            joint_offset=offset,
            shapes=tuple(shapes),
            disabled_pairs=frozenset(disabled),
        )

    # ------------------------------------------------------------------ queries
    @property
    def dof(self) -> int:
        return len(self.joint_names)

    def link_index(self, name: str) -> int:
        try:
            return self.link_names.index(name)
        except ValueError:
            raise URDFError(f"robot '{self.name}' has no link '{name}'; links: {', '.join(self.link_names)}") from None

    def moving_links(self) -> np.ndarray:
        """(L,) bool: links whose pose depends on some joint (the others never move)."""
        moving = np.zeros(len(self.link_names), dtype=bool)
        for i in range(1, len(self.link_names)):
            moving[i] = moving[self.parent[i]] or self.joint_type[i] != FIXED
        return moving

    def fk(self, q: np.ndarray, base: np.ndarray | None = None, out: np.ndarray | None = None) -> np.ndarray:
        """Poses of every link for a batch of configurations.

        Args:
            q: (..., n) joint positions.
            base: optional (4, 4) pose of the root link in the world.
            out: a C-contiguous (B, L, 4, 4) array to fill (B configurations: q is (B, n)),
                a slice of a larger one, say; None: a new one.
        Returns:
            (..., L, 4, 4) link poses (world frame if `base` is given, else root frame).
        """
        q = np.asarray(q, dtype=float)
        n = self.dof
        if q.shape[-1] != n:
            raise ValueError(f"robot '{self.name}' expects {n} joint values, got shape {q.shape}")
        batch = q.shape[:-1]
        qf = q.reshape(-1, n)
        L = len(self.link_names)
        out = self._fk_compiled(qf, base, out)
        return out.reshape(batch + (L, 4, 4))

    def _fk_compiled(self, qf: np.ndarray, base: np.ndarray | None, out: np.ndarray | None = None) -> np.ndarray:
        """FK in one compiled loop (`core.model.fk_kernel`): the quickest at every batch size."""
        if out is None:
            out = np.empty((qf.shape[0], len(self.link_names), 4, 4))
        elif out.shape != (qf.shape[0], len(self.link_names), 4, 4) or not out.flags.c_contiguous:
            raise ValueError(f"fk: out must be C-contiguous {(qf.shape[0], len(self.link_names), 4, 4)}")
        fk_tree(np.ascontiguousarray(qf), _EYE4 if base is None else np.asarray(base, dtype=float),
                *self._kernel_tree, out)
        return out

    @cached_property
    def _kernel_tree(self) -> tuple[np.ndarray, ...]:
        """The tree's arrays in the order and types `fk_tree` takes them."""
        A, Ks, K2s = self._local_terms
        ints = (np.ascontiguousarray(x, dtype=np.int64) for x in (self.parent, self.joint_type, self.joint_source))
        floats = (np.ascontiguousarray(x, dtype=float) for x in
                  (self.joint_multiplier, self.joint_offset, self.joint_origin[:, :3, 3], A, Ks, K2s, self.joint_axis))
        return (*ints, *floats)

    @cached_property
    def link_radii(self) -> np.ndarray:
        """(L,) radius [m] of a sphere about each link origin containing the link's collision
        geometry (0 for links without any)."""
        r = np.zeros(len(self.link_names))
        for sh in self.shapes:
            r[sh.link] = max(r[sh.link], float(np.linalg.norm(sh.origin[:3, 3])) + bounding_radius(sh))
        return r

    @cached_property
    def lever_arms(self) -> np.ndarray:
        """(n,) per joint, a sampled bound [m] on how far any collision geometry moves per
        unit of that joint (`core.model.lever_bounds.sampled_lever_arms`)."""
        return sampled_lever_arms(self)

    def lever_column(self, link: int, radius: float) -> np.ndarray:
        """(n,) per joint, a bound [m] valid in every configuration on how far any point
        within `radius` of link `link`'s origin moves per unit of that joint
        (`core.model.lever_bounds.lever_column`)."""
        return lever_column(self, link, radius)

    @cached_property
    def link_levers(self) -> np.ndarray:
        """(n, L) `lever_column` of every link for its own collision geometry
        (`link_radii`): a point of link l moves at most sum_j link_levers[j, l] |dq_j|."""
        return np.stack([self.lever_column(l, float(r)) for l, r in enumerate(self.link_radii)], axis=1)

    @cached_property
    def _local_terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per link: joint origin rotation A, A K and A K^2 (K: skew matrix of the axis)."""
        A = self.joint_origin[:, :3, :3].copy()
        K = np.zeros_like(A)
        x, y, z = self.joint_axis.T
        K[:, 0, 1], K[:, 0, 2], K[:, 1, 0], K[:, 1, 2], K[:, 2, 0], K[:, 2, 1] = -z, y, z, -x, -y, x
        return A, A @ K, A @ K @ K

    def jacobian(self, link_poses: np.ndarray, link: int) -> np.ndarray:
        """Geometric Jacobian of a link origin, from poses already computed by `fk`.

        Args:
            link_poses: (B, L, 4, 4) output of `fk`.
            link: index of the end link.
        Returns:
            (B, 6, n): rows are linear velocity (3) then angular velocity (3), same frame as poses.
        """
        idx, cols, mult, revolute, axes = self._jacobian_chain(link)
        B = link_poses.shape[0]
        p_end = link_poses[:, link, :3, 3]
        chain = link_poses[:, idx]  # (B, K, 4, 4)
        w = (chain[:, :, :3, :3] @ axes[:, :, None])[..., 0]  # (B, K, 3) joint axes in the world
        lin = np.where(revolute[:, None], cross(w, p_end[:, None] - chain[:, :, :3, 3]), w)
        parts = np.concatenate([lin, w * revolute[:, None]], axis=2) * mult[:, None]  # (B, K, 6)
        J = np.zeros((self.dof, B, 6))
        np.add.at(J, cols, np.swapaxes(parts, 0, 1))  # in chain order, from the end link up
        return np.ascontiguousarray(np.moveaxis(J, 0, 2))

    @cached_property
    def _chains(self) -> dict:
        return {}

    def _jacobian_chain(self, link: int):
        """The moving joints from `link` up to the root, in that order: their links (K,),
        columns, multipliers, whether revolute, and axes (K, 3); built once per link."""
        cache = self._chains
        if link not in cache:
            idx = []
            i = link
            while i > 0:
                if self.joint_type[i] != FIXED:
                    idx.append(i)
                i = self.parent[i]
            idx = np.array(idx, np.int64)
            cache[link] = (idx, np.array([self.joint_source[i] for i in idx], np.int64),
                           np.array([self.joint_multiplier[i] for i in idx], float),
                           np.array([self.joint_type[i] == REVOLUTE for i in idx], bool),
                           np.array([self.joint_axis[i] for i in idx], float).reshape(-1, 3))
        return cache[link]

    def clip(self, q: np.ndarray) -> np.ndarray:
        return np.clip(q, self.lower, self.upper)


def _close_over_fixed_joints(pairs: set, parent: np.ndarray, jtype: np.ndarray) -> set[tuple[int, int]]:
    """Links welded together by fixed joints act as one body: a pair disabled for one member
    is disabled for all of them, and welded links never collide with each other."""
    L = len(parent)
    body = np.arange(L)
    for i in range(1, L):
        if jtype[i] == FIXED:
            body[i] = body[parent[i]]
    members: dict[int, list[int]] = {}
    for i in range(L):
        members.setdefault(int(body[i]), []).append(i)
    body_pairs = {(int(body[a]), int(body[b])) for a, b in pairs}
    out = set()
    for i in range(L):
        for j in range(i + 1, L):
            bi, bj = int(body[i]), int(body[j])
            if bi == bj or (bi, bj) in body_pairs or (bj, bi) in body_pairs:
                out.add((i, j))
    return out
