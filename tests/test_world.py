from collections import Counter

import numpy as np
import pytest

from tamp_tether.geometry import pose
from tamp_tether.world import PositionTarget, Scene
from tamp_tether.world.collision import Attached


def test_two_robots_with_15_joints_each(world):
    names = world.kin.joint_names
    assert world.kin.nq == 30
    assert sum(n.startswith("master/") for n in names) == 15
    assert sum(n.startswith("assistant/") for n in names) == 15


def test_assistant_faces_the_master_across_the_table(world, scenario):
    q = world.home
    m = world.kin.frame_pose(q, "master/WAIST")
    a = world.kin.frame_pose(q, "assistant/WAIST")
    np.testing.assert_allclose(a[:3, 3], scenario.robots.assistant.base.xyz, atol=1e-12)
    assert 1.0 <= a[0, 3] - m[0, 3] <= 1.4  # WAIST to WAIST across the table
    # the assistant's forward axis points back at the master
    np.testing.assert_allclose(a[:3, 0], [-1.0, 0.0, 0.0], atol=1e-9)
    # its left arm is therefore on the master's right (negative y)
    assert world.kin.tcp_pose(q, "assistant.larm")[1, 3] < 0


def test_home_is_collision_free(world):
    assert not world.collision.in_collision(world.home)
    assert world.collision.contacts(world.home) == []
    assert world.collision.clearance(world.home).distance > 0


def test_arm_pushed_through_the_table_is_detected(world):
    arm = world.kin.arms["master.rarm"]
    target = np.array([0.40, -0.30, world.table.top - 0.05])  # TCP 5 cm inside the table
    res = world.ik.solve(world.home, [PositionTarget(arm.tcp_frame, target)], ["master.rarm"])
    assert res.converged
    q = res.q
    assert world.collision.in_collision(q)
    pairs = {frozenset((c.body_a, c.body_b)) for c in world.collision.contacts(q)}
    assert any("table" in p and any(b.startswith("master/") for b in p) for p in pairs)


def test_resting_tool_touches_the_table_only_when_not_declared_resting(world, scenario):
    T = scenario.tool_pose("start")
    assert not world.collision.in_collision(world.home, Scene(tool=T, tool_resting=True))
    contacts = world.collision.contacts(world.home, Scene(tool=T))
    assert [(c.body_a, c.body_b) for c in contacts] == [("table", "tool")]


def test_tool_carried_by_a_hand_moves_with_the_arm(world):
    arm = "master.rarm"
    T_tcp_tool = pose((0.0, 0.0, 0.0))
    scene = Scene(tool=Attached(arm, T_tcp_tool))
    q = world.home
    assert not world.collision.in_collision(q, scene)
    # lower the hand until the carried tool (not the hand) would go through the table:
    # the carried tool sits 0.10 m beyond the TCP along the approach axis
    scene_far = Scene(tool=Attached(arm, pose((0.0, 0.0, 0.10))))
    a = world.kin.arms[arm]
    hits = 0
    for j2 in np.linspace(-2.4, -0.6, 10):
        qq = q.copy()
        qq[a.q_index] = [0.0, -0.6, j2, 0.0, -0.6, 0.0]
        tool_contacts = [c for c in world.collision.contacts(qq, scene_far)
                         if "tool" in (c.body_a, c.body_b)]
        hits += bool(tool_contacts)
    assert hits > 0


def test_segment_clearance_above_the_table_is_its_height_minus_radius(world):
    r = world.scenario.cable.radius
    h = 0.15
    p0 = np.array([0.55, -0.05, world.table.top + h])
    p1 = np.array([0.75, 0.05, world.table.top + h])
    c = world.collision.segment_clearance(world.home, Scene(), p0, p1)
    assert c.distance == pytest.approx(h - r, abs=1e-6)
    assert "table" in (c.body_a, c.body_b)


def test_a_capsule_moved_and_resized_and_back_measures_as_at_first(world):
    """The cable capsules keep their shape's half length and radius on the Python side
    (``CollisionWorld._set_capsule``): a probe made long, thick, then set back to the
    first segment measures as it did, and each shape as its own geometry says."""
    top = world.table.top
    q = world.home
    short = (np.array([0.55, -0.05, top + 0.15]), np.array([0.60, -0.05, top + 0.15]))
    # a tilted segment: its lower end 0.05 m over the table
    tilted = (np.array([0.55, 0.10, top + 0.05]), np.array([0.75, 0.10, top + 0.25]))
    coll = world.collision
    first = coll.segment_clearance(q, Scene(), *short).distance
    thick = coll.segment_clearance(q, Scene(), *short, radius=0.05).distance
    low = coll.segment_clearance(q, Scene(), *tilted).distance
    again = coll.segment_clearance(q, Scene(), *short).distance
    r = world.scenario.cable.radius
    assert first == pytest.approx(0.15 - r, abs=1e-6)
    assert thick == pytest.approx(0.10, abs=1e-6)
    assert low == pytest.approx(0.05 - r, abs=1e-6)
    assert again == first


def test_the_geometry_helpers_are_numpy_s_answers_bit_for_bit():
    """``geometry.norm`` is ``np.linalg.norm`` to the bit on vectors of every kind the
    planner passes (and others); ``segment_pose`` puts a capsule's z axis on the
    segment, its origin at the middle."""
    from tamp_tether.geometry import norm, segment_pose

    rng = np.random.default_rng(5)
    vs = [rng.normal(size=3) * s for s in (1e-9, 1e-3, 1.0, 1e3) for _ in range(200)]
    vs += [np.zeros(3), np.arange(6.0)[::2], np.array([3, 4]), [1.0, 2.0, 2.0],
           rng.normal(size=(3, 1)), rng.normal(size=7).astype(np.float32)]
    for v in vs:
        assert norm(v) == float(np.linalg.norm(np.asarray(v, dtype=float))), v
    for _ in range(200):
        p0, p1 = rng.normal(size=3), rng.normal(size=3)
        T, half = segment_pose(p0, p1)
        R = T[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(T[:3, 3] + half * R[:, 2], p1, atol=1e-12)
        np.testing.assert_allclose(T[:3, 3] - half * R[:, 2], p0, atol=1e-12)
        np.testing.assert_array_equal(T[3], [0.0, 0.0, 0.0, 1.0])
    T, half = segment_pose(p0, p0)
    assert half == 0.0
    np.testing.assert_array_equal(T[:3, :3], np.eye(3))
    np.testing.assert_allclose(T[:3, 3], p0)


def test_cable_through_an_arm_is_a_collision_naming_the_cable(world):
    q = world.home
    T_hand = world.kin.frame_pose(q, world.kin.arms["master.rarm"].hand_link)
    palm = (T_hand @ [-0.06, 0.0, 0.0, 1.0])[:3]  # inside the gripper palm
    seg = (palm + [0.0, 0.0, -0.3], palm + [0.0, 0.0, 0.3])
    contacts = world.collision.contacts(q, Scene(cable=(seg,)))
    assert any("cable/0" in (c.body_a, c.body_b) and "master/rarm_hand" in (c.body_a, c.body_b)
               for c in contacts)
    # the same cable is allowed to touch a hand declared holding it
    held = Scene(cable=(seg,), cable_touching=frozenset({"master.rarm"}))
    assert not any("master/rarm_hand" in (c.body_a, c.body_b)
                   for c in world.collision.contacts(q, held))


def test_a_hand_holding_the_cable_may_touch_only_its_last_segment(world):
    """A free hand grabs the slider -> source segment (the cable's last): through the
    hand, that one is allowed, the tool -> slider one (the first) is still a collision."""
    q = world.home
    T_hand = world.kin.frame_pose(q, world.kin.arms["master.rarm"].hand_link)
    palm = (T_hand @ [-0.06, 0.0, 0.0, 1.0])[:3]
    through = (palm + [0.0, 0.0, -0.3], palm + [0.0, 0.0, 0.3])
    away = (palm + [0.0, 1.0, 0.5], palm + [0.0, 1.2, 0.5])  # far from every body
    holding = frozenset({"master.rarm"})

    def hand_hits(cable):
        return {c.body_a if c.body_b == "master/rarm_hand" else c.body_b
                for c in world.collision.contacts(q, Scene(cable=cable, cable_touching=holding))
                if "master/rarm_hand" in (c.body_a, c.body_b)}

    assert hand_hits((away, through)) == set()
    assert hand_hits((through, away)) == {"cable/0"}


def _every_pair(collision, q, scene):
    """The colliding pairs by the narrow phase run on every checked pair (no broad
    phase): the reference for the planner's queries."""
    import pinocchio as pin

    gd = collision._data_for(collision._mode(scene))
    collision._place(q, scene, gd)
    pin.computeCollisions(collision.geom_model, gd, False)
    out = {}
    for k, (ia, ib) in enumerate(collision._pair_bodies):
        if gd.activeCollisionPairs[k] and gd.collisionResults[k].isCollision():
            out[(collision._bodies[ia].name, collision._bodies[ib].name)] = None
    return list(out)


def test_broad_phase_agrees_with_pairwise_near_home(world, scenario):
    rng = np.random.default_rng(0)
    T = scenario.tool_pose("start")
    slider = np.array([0.45, -0.25, 1.25])
    cable = ((np.array([0.40, -0.35, 1.05]), slider - [0, 0, 0.02]),
             (slider + [0, 0, 0.02], np.array([0.55, 0.0, 1.75])))
    scenes = [Scene(), Scene(tool=T, tool_resting=True),
              Scene(tool=Attached("master.larm", pose((0, 0, 0.05)))),
              Scene(tool=Attached("master.rarm", pose((0, 0, 0.05))), cable=cable,
                    slider=Attached("assistant.larm", np.eye(4)))]
    arms = sorted(world.kin.arms)
    arm_of = dict(zip(world.collision.body_names, world.collision._arm_of, strict=True))
    n_coll = n_mine = 0
    for k in range(1000):
        q = world.home + rng.normal(0.0, 0.25, world.kin.nq)
        q = np.clip(q, world.kin.lower, world.kin.upper)
        s = scenes[k % 4]
        full = _every_pair(world.collision, q, s)
        assert world.collision.in_collision(q, s) == bool(full)
        assert [(c.body_a, c.body_b) for c in world.collision.contacts(q, s)] == full
        # asked for one arm: its pairs when it hits something, else all of them
        arm = arms[k % len(arms)]
        mine = [p for p in full if arm in (arm_of[p[0]], arm_of[p[1]])]
        got = [(c.body_a, c.body_b) for c in world.collision.contacts(q, s, arm)]
        assert got == (mine or full)
        n_coll += bool(full)
        n_mine += bool(mine) and mine != full
    assert 200 < n_coll < 800  # the sample holds both kinds
    assert n_mine > 50  # and configurations where the arm's pairs are only some of them


def test_queries_do_not_depend_on_call_history(world, scenario):
    q = world.home
    T = scenario.tool_pose("goal4")
    s = Scene(tool=T, tool_resting=True)
    first = world.collision.clearance(q, s)
    world.collision.in_collision(q, Scene(tool=Attached("master.rarm", np.eye(4))))
    world.collision.contacts(q, Scene(cable=((np.zeros(3), np.ones(3)),)))
    again = world.collision.clearance(q, s)
    # bit for bit: coal's cached GJK guess (which changed the last bits) is off
    assert (again.body_a, again.body_b) == (first.body_a, first.body_b)
    assert again.distance == first.distance


def test_a_curved_pair_s_distance_does_not_depend_on_the_queries_before():
    """The suction model's wrist is a cylinder: its distance to the forearm at one
    configuration is the same bits after 50 queries at others (with the cached GJK
    guess Pinocchio turns on, it differed every time)."""
    from conftest import SCENARIOS
    from tamp_tether.scenario import load_scenario
    from tamp_tether.world import build_world

    w = build_world(load_scenario(SCENARIOS / "pulley" / "suction_stack.yaml"))
    c = w.collision.exact()
    a, b, _ = c.pair_table()
    names = c.body_names
    k = np.array([next(i for i, (x, y) in enumerate(zip(a, b, strict=True))
                       if (names[x], names[y]) == ("master/LARM_J3", "master/LARM_J5"))])
    arm = w.kin.arms["master.larm"]
    rng = np.random.default_rng(0)
    q0 = w.home.copy()
    q0[arm.q_index] = rng.uniform(arm.lower, arm.upper)
    first = c.pair_distances(q0, Scene(), k)[0]
    for _ in range(50):
        q = w.home.copy()
        q[arm.q_index] = rng.uniform(arm.lower, arm.upper)
        c.pair_distances(q, Scene(), k)
        c.in_collision(q, Scene())
        assert c.pair_distances(q0, Scene(), k)[0] == first


def test_overlap_is_found_whatever_the_previous_query_was(world, scenario):
    """Regression: coal's narrow phase once missed a box-box overlap after a query
    in which the same pair was apart."""
    apart = Scene(tool=scenario.tool_pose("start"), tool_resting=True)
    inside = Scene(tool=pose((0.0, 0.2, 0.8)), tool_resting=True)  # in the master's stand
    q = world.home
    assert world.collision.contacts(q, apart) == []
    found = {frozenset((c.body_a, c.body_b)) for c in world.collision.contacts(q, inside)}
    assert frozenset(("master/WAIST", "tool")) in found
    assert world.collision.in_collision(q, inside)


def test_mesh_tool_shape_loads_with_its_hull(tmp_path):
    from conftest import WORKCELL, write_box_stl
    from tamp_tether.scenario import load_scenario
    from tamp_tether.world import build_world

    h = (0.1, 0.025, 0.02)
    write_box_stl(tmp_path / "box.stl", h)
    sc_path = tmp_path / "mesh.yaml"
    sc_path.write_text(f"extends: {WORKCELL}\ntool:\n  shapes:\n"
                       "    - {name: body, shape: mesh, file: box.stl}\n")
    w = build_world(load_scenario(sc_path))
    hull = w.tool.solids[0].hull_points
    np.testing.assert_allclose(hull.min(axis=0), [-h[0], -h[1], -h[2]])
    np.testing.assert_allclose(hull.max(axis=0), h)
    T = w.scenario.tool_pose("start")
    assert not w.collision.in_collision(w.home, Scene(tool=T, tool_resting=True))
    assert w.collision.contacts(w.home, Scene(tool=pose((0.0, 0.2, 0.8)), tool_resting=True))


def test_every_shipped_scenario_builds_its_world():
    """Every shipped scenario builds (build_world raises when fixed bodies intersect or
    a robot collides at its home pose), with its cable end where the file says."""
    from conftest import SCENARIOS
    from tamp_tether.scenario import load_scenario
    from tamp_tether.world import build_world

    for path in sorted(SCENARIOS.rglob("*.yaml")):
        sc = load_scenario(path)
        w = build_world(sc)
        assert w.cable_end.arm == (None if sc.cable.hand is None else f"master.{sc.cable.hand.arm}")


def test_a_margin_arm_collides_closer_than_its_margin(world):
    """An arm with a margin counts as colliding with the other robot bodies closer
    than the margin, the same as the distance between those pairs says (the broad
    phase's boxes are inflated to match), and only in a scene that asks for it."""
    import pinocchio as pin

    c = world.collision
    arm, other = "assistant.larm", "assistant.rarm"
    plain = Scene()
    margin = Scene(margin_arms=frozenset({arm}), margin=0.01)
    gd = c._data_for(c._mode(plain))
    rng = np.random.default_rng(3)
    n_free = n_near = 0
    for _ in range(1500):
        q = world.home.copy()
        for a in (arm, other):
            idx = world.kin.arms[a].q_index
            q[idx] = np.clip(q[idx] + rng.normal(0.0, 0.6, len(idx)), world.kin.lower[idx],
                             world.kin.upper[idx])
        if c.in_collision(q, plain):
            continue
        c._place(q, plain, gd)
        d = np.inf
        for k, (ia, ib) in enumerate(c._pair_bodies):
            on = {c._arm_of[ia], c._arm_of[ib]}
            if (gd.activeCollisionPairs[k] and c._bodies[ia].kind == c._bodies[ib].kind == "robot"
                    and arm in on and len(on) == 2):
                pin.computeDistance(c.geom_model, gd, k)
                d = min(d, gd.distanceResults[k].min_distance)
        assert c.in_collision(q, margin) == (d < 0.01)
        assert bool(c.contacts(q, margin)) == (d < 0.01)
        n_free += 1
        n_near += d < 0.01
    assert n_free > 50 and n_near >= 5  # the sample holds both kinds


def test_near_flags_the_pairs_a_moving_arm_brings_closer_than_the_margin(world):
    """``near`` is True where a pair with a body the arm moves (its links and hand, the
    tool it carries) is closer than the margin, as the pairs' distances say, or where
    anything collides; a close pair that the arm does not move does not count."""
    import pinocchio as pin

    c = world.collision
    arm, margin = "master.larm", 0.005
    T_tcp_tool = np.eye(4)
    T_tcp_tool[2, 3] = 0.12
    rng = np.random.default_rng(5)
    n_near = n_far = 0
    for scene in (Scene(), Scene(tool=Attached(arm, T_tcp_tool))):
        gd = c._data_for(c._mode(scene))
        moving = {"tool"} if scene.tool is not None else set()
        for _ in range(400):
            q = world.home.copy()
            idx = world.kin.arms[arm].q_index
            q[idx] = np.clip(q[idx] + rng.normal(0.0, 0.7, len(idx)), world.kin.lower[idx],
                             world.kin.upper[idx])
            if c.in_collision(q, scene):
                assert c.near(q, scene, margin, arm)
                continue
            c._place(q, scene, gd)
            d = np.inf
            for k, (ia, ib) in enumerate(c._pair_bodies):
                moves = any(c._arm_of[i] == arm or c._bodies[i].kind in moving
                            for i in (ia, ib))
                if gd.activeCollisionPairs[k] and moves:
                    pin.computeDistance(c.geom_model, gd, k)
                    d = min(d, gd.distanceResults[k].min_distance)
            assert c.near(q, scene, margin, arm) == (d < margin), d
            n_near += d < margin
            n_far += d >= margin
    assert n_near > 10 and n_far > 10
    # the master's left wrist turned until its closest pair is 3-5 mm apart: near at
    # 6 mm for that arm, not for the assistant's arms (their pairs are farther apart)
    exact = c.exact()
    gd = exact._data_for(exact._mode(Scene()))

    def closest_moved(q, a: str) -> float:
        exact._place(q, Scene(), gd)
        return min(pin.computeDistance(exact.geom_model, gd, k).min_distance
                   for k, (ia, ib) in enumerate(exact._pair_bodies)
                   if gd.activeCollisionPairs[k] and a in (exact._arm_of[ia], exact._arm_of[ib]))

    j4 = world.kin.q_index("master/LARM_JOINT4")
    q = world.home.copy()
    for step in np.linspace(0.0, 1.7, 171):
        q[j4] = world.home[j4] + step
        if 0.003 < closest_moved(q, arm) < 0.005:
            break
    else:
        pytest.fail("no wrist angle brings the pair 3-5 mm apart")
    others = ("assistant.larm", "assistant.rarm")
    assert all(closest_moved(q, a) > 0.01 for a in others)
    assert exact.near(q, Scene(), 0.006, arm)
    assert not exact.near(q, Scene(), 0.003, arm)
    assert not any(exact.near(q, Scene(), 0.006, a) for a in others)


def test_near_for_several_arms_is_near_for_any_of_them(world):
    """One ``near`` query for several arms answers as the queries for each together,
    over configurations where both arms move (half of them near for one arm only),
    with a tool carried by one of them and the slider by another."""
    c = world.collision
    arms = ("master.rarm", "master.larm")
    scenes = (Scene(), Scene(tool=Attached("master.rarm", np.eye(4)),
                             slider=Attached("assistant.larm", np.eye(4))))
    rng = np.random.default_rng(11)
    seen = Counter()
    for scene in scenes:
        for _ in range(300):
            q = world.home.copy()
            for a in arms:
                idx = world.kin.arms[a].q_index
                q[idx] = np.clip(q[idx] + rng.normal(0.0, 0.6, len(idx)),
                                 world.kin.lower[idx], world.kin.upper[idx])
            each = tuple(c.near(q, scene, 0.01, a) for a in arms)
            assert c.near(q, scene, 0.01, arms) == any(each), each
            seen[each] += 1
    assert seen[(True, False)] > 5 and seen[(False, True)] > 5 and seen[(False, False)] > 5


def test_close_pairs_are_every_pair_closer_than_the_bound_with_its_distance(world, scenario):
    """close_pairs (broad phase with a security margin, then world boxes) names every
    checked pair closer than ``within`` with its exact distance: the same set as the
    distances of all pairs computed one by one, over configurations near home and
    random ones (with the tool held and a cable segment), whatever was asked before."""
    import pinocchio as pin

    cw = world.collision
    kin = world.kin
    rng = np.random.default_rng(3)
    T_tool = pose([0.45, -0.2, 1.15])
    scene = Scene(tool=Attached("master.rarm", np.eye(4)),
                  cable=((np.array([0.45, -0.2, 1.2]), np.array([0.6, 0.0, 1.6])),))
    lo, hi = np.asarray(kin.lower), np.asarray(kin.upper)
    configs = [np.clip(world.home + rng.normal(0.0, 0.3, len(world.home)), lo, hi)
               for _ in range(40)] + [rng.uniform(lo, hi) for _ in range(20)]
    found = 0
    for within in (0.01, 0.03):
        for sc in (Scene(), Scene(tool=T_tool, tool_resting=False), scene):
            mode = cw._mode(sc)
            gd = pin.GeometryData(cw.geom_model)
            for q in configs:
                got = {}
                for _, c in cw.close_pairs(q, sc, within):
                    key = (c.body_a, c.body_b)
                    got[key] = min(got.get(key, np.inf), c.distance)
                cw._place(q, sc, gd)
                want = {}
                for k in cw._active_pairs(mode):
                    d = pin.computeDistance(cw.geom_model, gd, k).min_distance
                    ia, ib = cw._pair_bodies[k]
                    key = (cw._bodies[ia].name, cw._bodies[ib].name)
                    if d < within:
                        want[key] = min(want.get(key, np.inf), d)
                assert got.keys() == want.keys()
                # (GJK and, for a penetration depth, EPA start from the pair's last
                # query: equal to coal's tolerance, 1 um, and to 10 um inside)
                bad = {k: (got[k], want[k]) for k in got
                       if abs(got[k] - want[k]) >= (1e-6 if want[k] > 0 else 1e-5)}
                assert not bad, bad
                found += len(got)
    assert found > 100


def test_dropping_a_pair_mode_s_data_changes_no_answer(scenario):
    """A collision world that holds the query data of two pair modes at a time (the
    least recently used dropped, built again when met again) answers every query as
    one that holds them all: in_collision, contacts, near, close_pairs and the
    clearance, over scenes of seven pair modes asked in turn and random configurations."""
    from tamp_tether.world.world import build_world

    big = build_world(scenario).collision
    big.max_pair_modes = 100
    small = build_world(scenario).collision
    small.max_pair_modes = 2
    T = scenario.tool_pose("goal4")
    seg = (np.array([0.45, -0.2, 1.2]), np.array([0.6, 0.0, 1.6]))
    scenes = [Scene(), Scene(tool=T, tool_resting=True), Scene(tool=T),
              Scene(tool=Attached("master.rarm", np.eye(4))),
              Scene(tool=Attached("master.rarm", np.eye(4)), cable=(seg,)),
              Scene(tool=T, tool_resting=True, cable=(seg,)),
              Scene(tool=Attached("master.larm", np.eye(4)), tool_holders=frozenset(
                  {"master.larm"}))]
    kin = big.kin
    rng = np.random.default_rng(5)
    lo, hi = np.asarray(kin.lower), np.asarray(kin.upper)
    hits = 0
    for i in range(60):
        q = np.clip(kin.home + rng.normal(0.0, 0.4, len(lo)), lo, hi)
        s = scenes[i % len(scenes)]
        a, b = big.in_collision(q, s), small.in_collision(q, s)
        assert a == b
        hits += a
        assert big.contacts(q, s) == small.contacts(q, s)
        assert big.near(q, s, 0.02, "master.rarm") == small.near(q, s, 0.02, "master.rarm")
        assert big.close_pairs(q, s, 0.02) == small.close_pairs(q, s, 0.02)
        ca, cb = big.clearance(q, s), small.clearance(q, s)
        assert (ca.distance, ca.body_a, ca.body_b) == (cb.distance, cb.body_a, cb.body_b)
    assert small.data_evictions > 50 and big.data_evictions == 0
    assert 0 < hits < 60


def test_a_pair_mode_s_data_is_a_fresh_copy_of_the_template(scenario):
    """Once a world has dropped a pair mode's data, every mode's new query data is
    copied from one never-queried template: the cached GJK guess off and contacts on in
    every request, and a mode that changes its own data (its pairs, their margins)
    leaves the template and the other modes as they were. A world that never drops one
    holds no template (the memory of one more mode's data)."""
    import warnings

    from tamp_tether.world.world import build_world

    cw = build_world(scenario).collision
    cw.in_collision(cw.kin.home, Scene())
    assert cw._template is None
    cw.max_pair_modes = 2
    T = scenario.tool_pose("goal4")
    for s in (Scene(tool=T, tool_resting=True), Scene(tool=T), Scene()):
        cw.in_collision(cw.kin.home, s)
    assert cw.data_evictions > 0 and cw._template is not None
    a, b = cw._mode_data(), cw._mode_data()
    assert a is not b and cw._template not in (a, b)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        assert not any(r.enable_cached_gjk_guess for r in (*a.collisionRequests,
                                                            *a.distanceRequests))
    assert all(r.enable_contact for r in a.collisionRequests)
    a.deactivateAllCollisionPairs()
    a.collisionRequests[3].security_margin = 0.25
    for gd in (b, cw._template):
        assert all(gd.activeCollisionPairs)
        assert gd.collisionRequests[3].security_margin == 0.0


def test_tcp_poses_are_the_tcp_poses_worked_out_when_read(world, monkeypatch):
    """A gadget's source is given every assistant hand; each pose is computed only when
    the gadget reads it (a fixed anchor reads none), at the configuration asked for."""
    kin = world.kin
    q = world.home
    arms = world.arms_of("assistant")
    calls = []
    real = kin.tcp_pose
    monkeypatch.setattr(kin, "tcp_pose", lambda q_, a: calls.append(a) or real(q_, a))
    hands = kin.tcp_poses(q, arms)
    q[:] += 0.1  # the caller's array changes afterwards
    assert calls == [] and list(hands) == list(arms) and len(hands) == 2
    np.testing.assert_array_equal(hands[arms[1]], real(world.home, arms[1]))
    hands[arms[1]]
    assert calls == [arms[1]]
    with pytest.raises(KeyError):
        hands["master.rarm"]


def test_a_world_whose_query_data_was_dropped_answers_as_before(world, scenario):
    """``drop_query_data`` frees every pair mode's query data (the job does it after
    planning): the queries after it build theirs again and answer as before, to the
    bit (collisions, contacts, margins, the cable's clearance)."""
    rng = np.random.default_rng(3)
    T = scenario.tool_pose("start")
    slider = np.array([0.45, -0.25, 1.25])
    cable = ((np.array([0.40, -0.35, 1.05]), slider - [0, 0, 0.02]),
             (slider + [0, 0, 0.02], np.array([0.55, 0.0, 1.75])))
    scenes = [Scene(tool=T, tool_resting=True),
              Scene(tool=Attached("master.rarm", pose((0, 0, 0.05))), cable=cable,
                    slider=Attached("assistant.larm", np.eye(4)))]
    qs = [np.clip(world.home + rng.normal(0.0, 0.25, world.kin.nq), world.kin.lower,
                  world.kin.upper) for _ in range(40)]
    coll = world.collision

    def answers():
        out = []
        for k, q in enumerate(qs):
            s = scenes[k % 2]
            pairs = [(c.body_a, c.body_b) for c in coll.contacts(q, s)]
            out.append((coll.in_collision(q, s), pairs, coll.near(q, s, 0.02, "master.rarm"),
                        coll.segment_clearance(q, s, *cable[0]).distance,
                        coll.exact().in_collision(q, s)))
        return out

    before = answers()
    assert coll._datas  # the queries hold their modes' data
    dropped = coll.data_evictions
    coll.drop_query_data()
    assert not coll._datas and coll.data_evictions > dropped
    assert answers() == before
    assert any(a[0] for a in before) and not all(a[0] for a in before)


def test_pair_modes_set_by_pair_maps_are_the_pairs_and_margins_one_by_one(world):
    """A pair mode's query data (its active pairs and every pair's security margin),
    set through Pinocchio's pair maps, is what setting the pairs one by one gives: for
    scene modes with and without the tool, slider and cable, and for the margin modes
    that ``near`` and ``close_pairs`` build on them (in a world of its own: no mode
    built before)."""
    from tamp_tether.world import build_world

    c = build_world(world.scenario).collision
    scenes = [Scene(), Scene(tool=Attached("master.rarm", np.eye(4))),
              Scene(tool=Attached("master.larm", np.eye(4)),
                    slider=Attached("assistant.larm", np.eye(4)),
                    cable=((np.array([0.4, 0.0, 1.0]), np.array([0.4, 0.2, 1.2])),
                           (np.array([0.4, 0.2, 1.25]), np.array([0.4, 0.3, 2.0]))))]
    q = world.home
    checked = 0
    for scene in scenes:
        base = c._mode(scene)
        gd = c._data_for(base)
        ref = c._mode_data()  # one by one, as the pairs of the mode say
        ref.deactivateAllCollisionPairs()
        for k, m in c._pairs_of(base):
            ref.activateCollisionPair(k)
            if m > 0.0:
                ref.collisionRequests[k].security_margin = m
        _same_pairs(gd, ref)
        for arm, margin in (("master.rarm", 0.002), ("assistant.larm", 0.01),
                            (("master.rarm", "master.larm"), 0.002)):
            c.near(q, scene, margin, arm)
            arms = (arm,) if isinstance(arm, str) else arm
            carried = tuple(isinstance(p, Attached) and p.arm in arms
                            for p in (scene.tool, scene.slider))
            kinds = {k for k, on in zip(("tool", "slider"), carried, strict=True) if on}
            key = ("near", margin, arm, carried)
            near = c._datas[(*base, key)]
            one = c._mode_data()
            one.deactivateAllCollisionPairs()
            for k, active in enumerate(gd.activeCollisionPairs):
                req = one.collisionRequests[k]
                req.security_margin = gd.collisionRequests[k].security_margin
                if active:
                    one.activateCollisionPair(k)
                    ia, ib = c._pair_bodies[k]
                    if any(c._arm_of[i] in arms or c._bodies[i].kind in kinds
                           for i in (ia, ib)):
                        req.security_margin = max(margin, req.security_margin)
            _same_pairs(near, one)
            checked += 1
        c.close_pairs(q, scene, 0.03)
        within = c._datas[(*base, ("within", 0.03))]
        assert all(within.collisionRequests[k].security_margin == 0.03
                   for k, a in enumerate(within.activeCollisionPairs) if a)
        assert list(within.activeCollisionPairs) == list(gd.activeCollisionPairs)
    assert checked == 9


def _same_pairs(a, b) -> None:
    assert list(a.activeCollisionPairs) == list(b.activeCollisionPairs)
    assert sum(a.activeCollisionPairs) > 100
    ma = [r.security_margin for r in a.collisionRequests]
    mb = [r.security_margin for r in b.collisionRequests]
    assert ma == mb
    assert any(m > 0 for m in ma)
    # (each query sets the pairs' distance_upper_bound from their margins: not compared)
