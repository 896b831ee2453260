import numpy as np
import pytest

from core.collision.checker import CollisionChecker, WorldBatch
from core.collision.joint_motions import motion_free, motions_free
from core.model.robot_model import RobotModel
from core.model.scene import Arm, Box, Scene
from core.model.transforms import pose

from .conftest import random_configs


def _random_batch(scene, n, rng, objects=False):
    qs = tuple(random_configs(a.model, n, rng) for a in scene.arms)
    if not objects or not scene.objects:
        return WorldBatch(qs)
    M = len(scene.objects)
    poses = np.broadcast_to(np.stack([o.pose for o in scene.objects]), (n, M, 4, 4)).copy()
    holder = np.full((n, M), -1)
    # each state: one random object carried by a random arm, at its TCP
    for b in range(n):
        m = rng.integers(M)
        r = rng.integers(len(scene.arms))
        holder[b, m] = r
        poses[b, m] = scene.arms[r].tcp_pose(qs[r][b])
    return WorldBatch(qs, poses, holder)


@pytest.mark.parametrize("name,n,clearance", [("grid-2", 600, 0.0), ("bin-2", 400, 0.0), ("bin-2", 150, 0.005)])
def test_broad_phase_never_clears_a_colliding_state(name, n, clearance):
    from core.io import scenario

    sc = scenario.load(name)
    checker = CollisionChecker(sc.scene, clearance_m=clearance)
    batch = _random_batch(sc.scene, n, np.random.default_rng(7), objects=True)
    fast = checker.check(batch)
    exact = checker.check(batch, broad_phase=False)
    assert 0.05 < exact.mean() < 0.95  # the sample holds both cases
    assert not np.any(exact & ~fast), "broad phase said free where FCL found a collision"
    np.testing.assert_array_equal(fast, exact)


def test_the_box_gap_bounds_the_distance_of_two_boxes_from_below():
    """The separating-axis gap of two oriented boxes never exceeds FCL's distance, is that
    distance when the boxes are apart along a face normal, and with the edge axes within a
    fraction of a millimetre of it for boxes that come near in any pose; the distance of the
    points the projections find (what proves a pair too near) never falls below it."""
    import fcl

    from core.collision.sphere_levels import box_gap
    from core.model.transforms import rot_z

    rng = np.random.default_rng(5)
    N = 2000
    q = rng.normal(size=(N, 2, 4))
    q /= np.linalg.norm(q, axis=2, keepdims=True)
    w, x, y, z = np.moveaxis(q, 2, 0)
    R = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                  2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                  2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1).reshape(N, 2, 3, 3)
    c = rng.uniform(-0.3, 0.3, (N, 2, 3))
    h = rng.uniform(0.01, 0.1, (N, 2, 3))
    gap = box_gap(R[:, 0], c[:, 0], h[:, 0], R[:, 1], c[:, 1], h[:, 1])
    req = fcl.DistanceRequest()
    d = np.zeros(N)
    for k in range(N):
        oa, ob = (fcl.CollisionObject(fcl.Box(*(2 * h[k, i])), fcl.Transform(R[k, i], c[k, i])) for i in range(2))
        d[k] = max(fcl.distance(oa, ob, req, fcl.DistanceResult()), 0.0)
        assert gap[k] <= d[k] + 1e-9
    assert (gap > 0).sum() > N // 4  # most apart pairs are told apart
    near = (d > 0) & (d < 0.03)
    assert near.sum() > 20 and np.mean(d[near] - np.maximum(gap[near], 0.0)) < 0.0005  # face normals alone: 3 mm
    # two points, one in each box: never nearer than the boxes are, 0 where they overlap, and
    # mostly near the distance when they come near
    from core.model.separation import box_distance_above

    x, y = np.empty(3), np.empty(3)
    above = np.array([box_distance_above(R[k, 0], c[k, 0], h[k, 0], R[k, 1], c[k, 1], h[k, 1], x, y)
                      for k in range(N)])
    assert np.all(above >= d - 1e-9)
    assert np.all(above[d == 0] < 0.02) and (above[d == 0] < 1e-9).mean() > 0.5
    assert np.median(above[near] - d[near]) < 0.002
    # the compiled gap is numpy's, up to the order of its sums
    from core.model.separation import box_gap as _box_gap_numpy

    np.testing.assert_allclose(gap, _box_gap_numpy(R[:, 0], c[:, 0], h[:, 0], R[:, 1], c[:, 1], h[:, 1]),
                               rtol=0, atol=1e-13)
    # a cube 3 cm above a slab, turned about the vertical: the gap is the distance
    slab, cube = np.array([0.2, 0.2, 0.01]), np.array([0.02, 0.02, 0.02])
    for turn in (0.0, 0.3, 1.0):
        g = box_gap(np.eye(3)[None], np.zeros((1, 3)), slab[None], rot_z(turn)[:3, :3][None],
                    np.array([[0.05, 0.0, 0.01 + 0.03 + 0.02]]), cube[None])
        np.testing.assert_allclose(g, 0.03, atol=1e-12)


def test_broad_phase_conservative_per_pair_in_focus_mode(grid4):
    checker = CollisionChecker(grid4.scene)
    batch = _random_batch(grid4.scene, 200, np.random.default_rng(8))
    for focus in (0, 2):
        np.testing.assert_array_equal(checker.check(batch, focus=focus),
                                      checker.check(batch, focus=focus, broad_phase=False))


def test_focus_sees_exactly_the_pairs_of_that_arm(grid2):
    checker = CollisionChecker(grid2.scene)
    batch = _random_batch(grid2.scene, 400, np.random.default_rng(9))
    contacts = checker.contacts(batch)
    for focus, name in enumerate(["left", "right"]):
        expected = sorted({c.state for c in contacts if c.a.startswith(name + ":") or c.b.startswith(name + ":")})
        got = np.flatnonzero(checker.check(batch, focus=focus)).tolist()
        assert got == expected


def test_contacts_name_the_pair(grid2):
    sc = grid2.scene
    checker = CollisionChecker(sc)
    rest = sc.rest_configurations()
    assert checker.check_configuration(rest) == []
    # point the left arm straight down into the table
    down = rest[0].copy()
    down[1] = 1.6
    kinds = {(c.kind, c.b) for c in checker.check_configuration([down, rest[1]])}
    assert ("robot-environment", "table") in kinds


def test_arm_arm_collision_is_found_and_named(grid2):
    sc = grid2.scene
    checker = CollisionChecker(sc)
    # both arms reach straight at each other at shoulder height
    left = np.array([0.0, 1.57, 0.0, -0.07, 0.0, 1.6, 0.0])
    right = left.copy()
    # left base faces +y; turn its arm to +x (towards the right arm) and the right one to -x
    left[0], right[0] = -1.5708, 1.5708
    cs = checker.check_configuration([left, right])
    assert any(c.kind == "robot-robot" and c.a.startswith("left:") and c.b.startswith("right:") for c in cs)


def test_check_arm_and_motion(grid2):
    sc = grid2.scene
    checker = CollisionChecker(sc)
    rest = sc.rest_configurations()
    q_goal = rest[0].copy()
    q_goal[1] = 1.6  # into the table
    assert not checker.check_arm(0, rest[0][None])[0]
    assert checker.check_arm(0, q_goal[None])[0]
    assert motion_free(checker, 0, rest[0], rest[0] + 0.05)
    assert not motion_free(checker, 0, rest[0], q_goal, resolution_rad=0.05)
    # the other arm moving along with the samples: a callable of the motion fraction
    seen = []

    def others(s):
        seen.append(len(s))
        return [None, np.broadcast_to(rest[1], (len(s), 7))]

    assert motion_free(checker, 0, rest[0], rest[0] + 0.1, resolution_rad=0.01, others=others)
    assert seen == [10]


def test_object_carried_and_resting(bin2):
    sc = bin2.scene
    checker = CollisionChecker(sc)
    rest = sc.rest_configurations()
    M = len(sc.objects)
    resting = np.stack([o.pose for o in sc.objects])[None]
    # resting cubes in their bins do not collide with bins or table (contact margin)
    assert not checker.check(WorldBatch(tuple(r[None] for r in rest), resting, np.full((1, M), -1)))[0]
    # a cube moved onto the other arm's elbow collides with that arm
    moved = resting.copy()
    elbow = sc.arms[1].fk(rest[1])[sc.arms[1].model.link_index("link4")]
    moved[0, 0] = elbow
    hit_resting = checker.contacts(WorldBatch(tuple(r[None] for r in rest), moved, np.full((1, M), -1)))
    assert any(c.kind == "robot-object" and c.b == "cube-0" for c in hit_resting)
    # a cube in the hand: touching the hand and fingers is allowed only for the arm holding it
    in_hand = resting.copy()
    in_hand[0, 0] = sc.arms[1].tcp_pose(rest[1])
    in_hand[0, 0, :3, 3] -= in_hand[0, 0, :3, 2] * 0.03  # pushed up into the palm (TCP z points out)
    free = np.full((1, M), -1)
    cs = checker.contacts(WorldBatch(tuple(r[None] for r in rest), in_hand, free))
    assert any(c.kind == "robot-object" and c.a == "right:tool" for c in cs)
    holder = np.full((1, M), -1)
    holder[0, 0] = 1
    cs = checker.contacts(WorldBatch(tuple(r[None] for r in rest), in_hand, holder))
    assert not any(c.kind == "robot-object" and c.b == "cube-0" for c in cs)
    # a carried cube pushed into a bin wall is an object-environment collision
    wall = next(o for o in sc.obstacles if o.name == "bin-n-wall-s")
    moved2 = resting.copy()
    moved2[0, 0] = wall.pose
    cs = checker.contacts(WorldBatch(tuple(r[None] for r in rest), moved2, holder))
    assert any(c.kind == "object-environment" and c.b == "bin-n-wall-s" for c in cs)


def test_real_panda_meshes_in_a_scene(erd_panda_urdf):
    srdf = erd_panda_urdf.replace("urdf/panda.urdf", "srdf/panda.srdf")
    model = RobotModel.from_urdf(erd_panda_urdf, srdf_path=srdf)
    ready = np.array([0, -0.785, 0, -2.356, 0, 1.571, 0.785, 0.02])
    arms = (Arm("a", model, pose((-0.4, 0, 0)), ready, model.link_index("panda_hand_tcp")),
            Arm("b", model, pose((0.4, 0, 0), (0, 0, np.pi)), ready, model.link_index("panda_hand_tcp")))
    scene = Scene(arms, (Box("table", np.array([2.0, 1.0, 0.05]), pose((0, 0, -0.025))),))
    checker = CollisionChecker(scene)
    assert checker.check_configuration([ready, ready]) == []
    reach = ready.copy()
    reach[1], reach[3] = 1.2, -0.3  # both lean forward: hands meet in the middle
    cs = checker.check_configuration([reach, reach])
    assert any(c.kind == "robot-robot" for c in cs)
    batch = _random_batch(scene, 300, np.random.default_rng(4))
    np.testing.assert_array_equal(checker.check(batch), checker.check(batch, broad_phase=False))


def test_batched_motions_match_one_by_one(grid2):
    sc = grid2.scene
    checker = CollisionChecker(sc)
    rng = np.random.default_rng(11)
    model = sc.arms[0].model
    a = random_configs(model, 60, rng)
    b = a + rng.normal(scale=0.4, size=a.shape)
    b = np.clip(b, model.lower, model.upper)
    others = [None, sc.arms[1].rest]
    batched = motions_free(checker, 0, a, b, resolution_rad=0.03, others=others)
    single = np.array([motion_free(checker, 0, x, y, resolution_rad=0.03, others=others) for x, y in zip(a, b)])
    np.testing.assert_array_equal(batched, single)
    assert 0 < batched.sum() < len(a)


@pytest.mark.parametrize("name,clearance", [("grid-4", 0.0), ("bin-2", 0.01)])
def test_contacts_once_name_the_same_pairs_each_once(name, clearance):
    """What is in the way along many states: the pairs every state's contacts name, each
    named once, with the states it names being states where that pair is in contact."""
    from core.io import scenario

    sc = scenario.load(name)
    checker = CollisionChecker(sc.scene, clearance_m=clearance)
    batch = _random_batch(sc.scene, 400, np.random.default_rng(5), objects=True)
    every = checker.contacts(batch)
    once = checker.contacts(batch, once=True)
    pairs = [(c.a, c.b) for c in once]
    assert len(pairs) == len(set(pairs)) and set(pairs) == {(c.a, c.b) for c in every}
    assert len(once) < len(every)
    assert {(c.state, c.a, c.b) for c in once} <= {(c.state, c.a, c.b) for c in every}


@pytest.mark.parametrize("name,clearance", [("grid-2", 0.0), ("grid-4", 0.0), ("bin-2", 0.0), ("bin-2", 0.01)])
def test_compiled_broad_phase_agrees_with_the_numpy_reference(name, clearance):
    """The compiled broad phase (one loop over states and pairs) passes on exactly the
    candidates the numpy levels do, with the same proven contacts: same verdicts and the same
    named contacts, whole scene and one arm against the others, with a clearance
    and with a designed contact exempted."""
    from core.io import scenario

    sc = scenario.load(name)
    fast = CollisionChecker(sc.scene, clearance_m=clearance)
    ref = CollisionChecker(sc.scene, compiled=False, clearance_m=clearance)
    assert fast.compiled and not ref.compiled
    batch = _random_batch(sc.scene, 600, np.random.default_rng(21), objects=True)
    exempts = [frozenset()]
    if sc.scene.objects:
        exempts.append(fast.exempt_pairs(arm=0, links=sc.scene.arms[0].touch_links, target=("object", 0)))
    tables = fast._tables_for(None, frozenset())
    for focus in (None, 0):
        for exempt in exempts:
            np.testing.assert_array_equal(fast.check(batch, focus=focus, exempt=exempt),
                                          ref.check(batch, focus=focus, exempt=exempt))
            assert sorted(map(repr, fast.contacts(batch, focus=focus, exempt=exempt))) == sorted(
                map(repr, ref.contacts(batch, focus=focus, exempt=exempt)))
        got = fast._candidates(batch, focus, frozenset(), clearance, True)[2]
        want = ref._candidates(batch, focus, frozenset(), clearance, True)[2]
        assert [len(c[1]) for c in got] == [len(c[1]) for c in want] and len(got) == len(want)
        for (t, b, p, sure), (t_ref, b_ref, p_ref, sure_ref) in zip(got, want):
            order, order_ref = np.lexsort((p, b)), np.lexsort((p_ref, b_ref))
            np.testing.assert_array_equal(b[order], b_ref[order_ref])
            np.testing.assert_array_equal(t.a[p[order]], t_ref.a[p_ref[order_ref]])
            np.testing.assert_array_equal(sure[order], sure_ref[order_ref])
    hit = fast.check(batch)
    assert 0 < hit.sum() < len(hit)
    assert len(tables["arm-arm"]) and any(c[3].any() for c in fast._candidates(batch, None, frozenset(), clearance,
                                                                                True)[2])


@pytest.mark.parametrize("name", ["grid-2", "bin-2"])
def test_distances_bound_fcl_from_below_and_prove_only_real_contacts(name):
    """What the certified checks stand on: every pair `distances` lists has a lower bound at
    most its FCL distance, a pair it calls in contact really collides, and a pair it does
    not list (in a state it looked at) is at least the margin apart."""
    import fcl

    from core.io.scenario import load

    sc = load(name).scene
    chk = CollisionChecker(sc, clearance_m=0.005)
    rng = np.random.default_rng(3)
    qs = tuple(rest + rng.normal(scale=0.6, size=(60, 7)) for rest in sc.rest_configurations())
    batch = WorldBatch(qs)
    within = 0.03
    near = chk.distances(batch, within_m=within)
    exact = chk.pair_distances(batch, near.state, near.a, near.b)
    assert len(near.state) > 50
    assert np.all(near.distance <= np.maximum(exact, 0.0) + 1e-9)
    assert np.all(exact[near.contact] < 0)  # proven contacts collide
    listed = set(zip(near.state.tolist(), near.a.tolist(), near.b.tolist()))
    m = chk.model
    link_poses = [a.fk(q) for a, q in zip(sc.arms, qs)]
    req = fcl.DistanceRequest()
    for table in m.pairs.values():  # the pairs left out are at least `within` apart
        for p in rng.choice(len(table), size=min(40, len(table)), replace=False) if len(table) else []:
            ga, gb = sorted((int(table.a[p]), int(table.b[p])))
            if m.geoms[ga].owner == "object" or m.geoms[gb].owner == "object":
                continue
            for s in range(0, 60, 7):
                if (s, ga, gb) in listed:
                    continue
                oa, ob = chk._posed(ga, gb, s, link_poses, None)
                d = fcl.distance(oa, ob, req, fcl.DistanceResult())
                assert d >= within - 1e-6, (m.geoms[ga].name, m.geoms[gb].name, d)


def test_a_box_shaped_link_near_a_box_is_bounded_by_their_box_gap_not_its_spheres():
    """bin-2's gripper and fingers are boxes, as are the bins' walls: the lower bound
    `distances` gives such a pair is within a fraction of a millimetre of FCL's distance
    (its covering spheres alone fall centimetres short), so certified checks and clearance
    checks rarely need FCL for them."""
    from core.io.scenario import load

    sc = load("bin-2").scene
    chk = CollisionChecker(sc, clearance_m=0.005)
    rng = np.random.default_rng(3)
    batch = WorldBatch(tuple(rest + rng.normal(scale=1.0, size=(300, 7)) for rest in sc.rest_configurations()))
    near = chk.distances(batch, within_m=0.03)
    exact = chk.pair_distances(batch, near.state, near.a, near.b)
    m = chk.model
    boxes = (near.a < m.n_robot_geoms) & (near.b >= m.n_robot_geoms) & (exact > 0)
    boxes &= m.robot_box[np.minimum(near.a, m.n_robot_geoms - 1)]
    assert boxes.sum() > 20
    assert np.all(near.distance[boxes] <= exact[boxes] + 1e-9)
    assert np.mean(exact[boxes] - near.distance[boxes]) < 0.001


def test_a_clearance_makes_near_states_not_free_and_exemptions_lift_it(grid2):
    """With a clearance, a state whose pen is 3 mm above the paper is not free; exempting
    the pen-on-paper pair makes it free again, and a 0 mm check never flagged it."""
    from core.model.inverse_kinematics import solve_target
    from core.model.tasks import ToolTarget

    arm = grid2.scene.arms[0]
    q = solve_target(arm, ToolTarget(np.array([-0.1, 0.3, 0.003]), np.diag([1.0, -1.0, -1.0]), free_yaw=True),
                     arm.rest[None])[0]
    others = [arm.rest, grid2.scene.arms[1].rest]
    plain = CollisionChecker(grid2.scene)
    roomy = CollisionChecker(grid2.scene, clearance_m=0.005)
    assert not plain.check_arm(0, q[None], others)[0]
    assert roomy.check_arm(0, q[None], others)[0]
    (c,) = [c for c in roomy.contacts(WorldBatch((q[None], others[1][None])), focus=0)]
    assert (c.a, c.b) == ("left:tool", "table") and 0.002 < c.distance_m < 0.004 and "within the clearance" in str(c)
    table = next(k for k, b in enumerate(grid2.scene.obstacles) if b.name == "table")
    pen = roomy.exempt_pairs(arm=0, links=arm.touch_links, target=("static", table))
    assert not roomy.check_arm(0, q[None], others, exempt=pen)[0]


def test_arms_fk_fills_one_array_the_broad_phase_reads_as_it_is(grid2):
    """Link poses of several arms computed into views of one array (what a check reads
    without copying them together) equal each arm's own FK; poses from elsewhere are not
    taken for such views."""
    from core.collision.batch import arms_fk, stacked

    arms = grid2.scene.arms
    rng = np.random.default_rng(2)
    qs = [random_configs(a.model, 9, rng) for a in arms]
    views = arms_fk(arms, qs)
    for a, q, P in zip(arms, qs, views):
        np.testing.assert_array_equal(P, a.fk(q))
    base = stacked(views)
    assert base is not None and base.shape == (len(arms),) + views[0].shape
    assert stacked([a.fk(q) for a, q in zip(arms, qs)]) is None
    assert stacked(views[::-1]) is None
    with pytest.raises(ValueError, match="out must be"):
        arms[0].fk(qs[0], out=np.empty((3, 2, 4, 4)))
