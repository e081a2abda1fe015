"""Clearance certified between samples: the motion bounds hold, a certified bound is
a true lower bound, and a move through a contact between two clear ends is not
certified."""

import numpy as np
import pinocchio as pin
import pytest

from tamp_tether.certify import Certifier, Movers
from tamp_tether.world import Scene
from tamp_tether.world.bounds import ChainBounds, corners, interval_lower_bound

ARMS = ("master.rarm", "master.larm", "assistant.larm", "assistant.rarm")


def _random_move(world, rng, step, arms=ARMS):
    """Two configurations: every joint of ``arms`` at random within its limits, then
    moved by up to ``step`` rad."""
    kin = world.kin
    q_a = world.home.copy()
    for name in arms:
        arm = kin.arms[name]
        q_a[arm.q_index] = rng.uniform(arm.lower, arm.upper)
    q_b = q_a.copy()
    for name in arms:
        arm = kin.arms[name]
        q_b[arm.q_index] = np.clip(q_a[arm.q_index] + rng.uniform(-step, step, len(arm.q_index)),
                                   arm.lower, arm.upper)
    return q_a, q_b


def _corners_along(world, q_a, q_b, taus):
    """Per tau, every robot body's shape corners in the world (one array per body)."""
    model, data = world.kin.model, world.kin.model.createData()
    gm = world.collision.geom_model
    out = []
    for tau in taus:
        q = (1 - tau) * q_a + tau * q_b
        pin.forwardKinematics(model, data, q)
        pts = {}
        for name, (joint, _, _) in world.collision.body_balls().items():
            M = data.oMi[joint].homogeneous
            geoms = [g for g in gm.geometryObjects if g.parentJoint == joint
                     and model.frames[g.parentFrame].name == name]
            pts[name] = np.concatenate([corners(g.geometry, M @ g.placement.homogeneous)
                                        for g in geoms])
        out.append(pts)
    return out


@pytest.mark.parametrize("tight", [False, True], ids=["loose", "tight"])
def test_no_point_of_a_link_moves_farther_than_its_bound(world, tight):
    """Over 40 random straight moves of all four arms (up to 0.3 rad a joint, and up to
    0.01 rad), every corner of every link's shapes stays within tau x its body's bound
    of where it started, at 21 points along the move; for the small moves the tight
    bound is well below the loose one."""
    rng = np.random.default_rng(3)
    chain = ChainBounds(world.kin.model)
    balls = world.collision.body_balls()
    names = list(balls)
    joints = np.array([j for j, _, _ in balls.values()])
    local = np.array([c for _, c, _ in balls.values()])
    radii = np.array([r for _, _, r in balls.values()])
    taus = np.linspace(0.0, 1.0, 21)
    ratios = []
    for k in range(40):
        q_a, q_b = _random_move(world, rng, 0.3 if k % 2 else 0.01)
        dq = chain.step(q_a, q_b)
        Ts = chain.frames(q_a)
        centres = np.einsum("nij,nj->ni", Ts[joints, :3, :3], local) + Ts[joints, :3, 3]
        loose = chain.loose(joints, np.linalg.norm(local, axis=1) + radii, dq)
        bound = chain.moved(Ts, joints, centres, radii, dq) if tight else loose
        assert np.all(bound <= loose + 1e-12)
        if k % 2 == 0:
            moving = loose > 0
            ratios.append(np.mean(bound[moving] / loose[moving]))
        path = _corners_along(world, q_a, q_b, taus)
        for tau, pts in zip(taus, path, strict=True):
            for i, name in enumerate(names):
                moved = np.linalg.norm(pts[name] - path[0][name], axis=1).max()
                assert moved <= tau * bound[i] + 1e-9, (name, tau)
    if tight:
        assert np.mean(ratios) < 0.8


def test_a_link_moves_against_another_of_its_robot_no_farther_than_its_bound(world):
    """Two links of one robot: with the joints carrying both held still (``still``: how
    many of the link's chain from the root, ``ChainBounds.shared``), the bound holds
    for how far the link's shape corners move in the frame of the last joint carrying
    both, over 20 random moves of all four arms (up to 0.3 rad a joint, and up to
    0.01 rad), at 21 points along the move; and it is below the bound in the world."""
    rng = np.random.default_rng(5)
    model = world.kin.model
    chain = ChainBounds(model)
    balls = world.collision.body_balls()
    pairs = [("master/rarm_hand", "master/larm_hand"), ("master/rarm_hand", "master/RARM_J2"),
             ("master/LARM_J4", "master/CHEST"), ("assistant/larm_hand", "assistant/LARM_J3")]
    taus = np.linspace(0.0, 1.0, 21)
    data = model.createData()
    for k in range(20):
        q_a, q_b = _random_move(world, rng, 0.3 if k % 2 else 0.01)
        dq = chain.step(q_a, q_b)
        Ts = chain.frames(q_a)
        path = _corners_along(world, q_a, q_b, taus)
        for name_a, name_b in pairs:
            (ja, ca, ra), (jb, _, _) = balls[name_a], balls[name_b]
            shared = chain.shared(ja, jb)
            assert shared >= 1
            frame = int(model.supports[ja][shared])  # the last joint carrying both
            assert frame in [int(j) for j in model.supports[jb]]
            centre = Ts[ja, :3, :3] @ ca + Ts[ja, :3, 3]
            args = (Ts, np.array([ja]), centre[None], np.array([ra]), dq)
            bound = chain.moved(*args, still=np.array([shared]))[0]
            assert bound <= chain.moved(*args)[0] + 1e-12
            rel = []
            for tau, pts in zip(taus, path, strict=True):
                pin.forwardKinematics(model, data, (1 - tau) * q_a + tau * q_b)
                M = data.oMi[frame].inverse().homogeneous
                rel.append(pts[name_a] @ M[:3, :3].T + M[:3, 3])
            for tau, x in zip(taus, rel, strict=True):
                assert np.linalg.norm(x - rel[0], axis=1).max() <= tau * bound + 1e-9, \
                    (name_a, name_b, tau)


def test_the_interval_bound_is_the_smallest_of_the_two_cones():
    assert interval_lower_bound(0.01, 0.01, 0.004) == pytest.approx(0.008)
    assert interval_lower_bound(0.01, 0.01, 0.03) == pytest.approx(-0.005)
    # one end far: the bound from the near end alone
    assert interval_lower_bound(0.05, 0.01, 0.02) == pytest.approx(0.03)
    # dense check of the definition
    for da, db, m in [(0.003, 0.007, 0.006), (0.02, 0.001, 0.004), (0.0, 0.0, 0.001)]:
        taus = np.linspace(0, 1, 10001)
        want = np.min(np.maximum(da - taus * m, db - (1 - taus) * m))
        assert interval_lower_bound(da, db, m) == pytest.approx(want, abs=1e-6)


def _certifier(world):
    return Certifier(world, 0.01, 0.0, 0.0, lambda q, ctx: (Scene(), np.zeros((2, 3))))


def _dense_min(world, q_a, q_b, n=400):
    return min(world.collision.clearance((1 - t) * q_a + t * q_b).distance
               for t in np.linspace(0.0, 1.0, n))


def test_a_certified_bound_holds_between_the_samples(world):
    """On random small moves with clear ends, the certified smallest distance is at
    most every distance measured densely (400 points) along the move."""
    rng = np.random.default_rng(5)
    done = 0
    while done < 6:
        q_a, q_b = _random_move(world, rng, 0.25)
        if world.collision.in_collision(q_a) or world.collision.in_collision(q_b):
            continue
        cert = _certifier(world)
        cert.interval(cert.probe(0.0, q_a, ()), cert.probe(1.0, q_b, ()), Movers())
        lowest = min(v for v in cert.out.minimum.values() if v is not None)
        assert lowest <= _dense_min(world, q_a, q_b) + 1e-9
        done += 1


def test_a_move_through_a_contact_between_two_clear_ends_is_not_certified(world):
    """The master's right arm swept through the other arm or the table between two
    collision-free configurations: both ends are clear, the middle is not; the
    certifier says the interval is not certified, naming a pair."""
    rng = np.random.default_rng(11)
    coll = world.collision.exact()  # the certifier's world: contact is distance 0
    q_a, q_b = _through_contact(world, rng, coll)
    cert = _certifier(world)
    cert.interval(cert.probe(0.0, q_a, ()), cert.probe(1.0, q_b, ()), Movers())
    assert cert.out.uncertified
    t_a, t_b, _, a, b = cert.out.uncertified[0]
    assert 0.0 <= t_a < t_b <= 1.0 and a and b
    assert min(v for v in cert.out.minimum.values() if v is not None) <= 0.0


def _through_contact(world, rng, coll):
    """A move of the master's right arm through a contact between two clear ends."""
    for _ in range(2000):
        q_a, q_b = _random_move(world, rng, 1.2, ("master.rarm",))
        if coll.in_collision(q_a) or coll.in_collision(q_b):
            continue
        if coll.in_collision((q_a + q_b) / 2):
            return q_a, q_b
    pytest.fail("no move through a contact found")


def _wiggled(world, q, k):
    """q with the master's right arm moved by 2 mrad or less (the k-th of a series)."""
    arms = world.kin.arms["master.rarm"].q_index
    out = q.copy()
    out[arms] += 0.002 * np.sin(k + np.arange(len(arms)))
    return out


def _run_of(world, coll, qs):
    """A certifier that has certified the samples qs (0.1 s apart, one context) as a
    run; every sample is clear."""
    assert not any(coll.in_collision(q) for q in qs)
    cert = _certifier(world)
    cert.run([cert.probe(0.1 * k, q, (), lazy=True) for k, q in enumerate(qs)],
             lambda a, b: Movers())
    return cert


def test_a_run_of_samples_is_certified_move_by_move(world):
    """The validator's way (Certifier.run over a run of samples, bounded over ranges of
    moves with the joints' path lengths summed, then move by move): 40 samples, small
    clear moves about q_a, one move through a contact to q_b, small clear moves about
    q_b. Only that move is not certified; the certified figure is at most the smallest
    distance measured at the samples."""
    coll = world.collision.exact()
    q_a, q_b = _through_contact(world, np.random.default_rng(11), coll)
    qs = [_wiggled(world, q_a if k < 20 else q_b, k) for k in range(40)]
    cert = _run_of(world, coll, qs)
    assert cert.out.intervals == 39
    assert cert.out.uncertified
    for t_a, t_b, *_ in cert.out.uncertified:
        assert 1.9 - 1e-9 <= t_a < t_b <= 2.0 + 1e-9
    lowest = min(v for v in cert.out.minimum.values() if v is not None)
    assert lowest <= min(coll.clearance(q).distance for q in qs) + 1e-9


def test_the_batched_forward_kinematics_is_pinocchios(world):
    """ChainBounds.frames over many configurations at once gives every joint's
    placement as Pinocchio's forward kinematics does: on the world's four arms, and on
    a chain of revolute and prismatic joints about and along each axis."""
    chain_model = pin.Model()
    rng = np.random.default_rng(7)
    parent = 0
    for k, joint in enumerate([pin.JointModelRX(), pin.JointModelPY(), pin.JointModelRZ(),
                               pin.JointModelPX(), pin.JointModelRY(), pin.JointModelPZ()]):
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
        parent = chain_model.addJoint(parent, joint, placement, f"j{k}")
    chain_model.lowerPositionLimit = -np.ones(chain_model.nq)
    chain_model.upperPositionLimit = np.ones(chain_model.nq)
    for model in (world.kin.model, chain_model):
        data = model.createData()
        qs = np.array([pin.randomConfiguration(model) for _ in range(20)])
        frames = ChainBounds(model).frames(qs)
        for q, F in zip(qs, frames, strict=True):
            pin.forwardKinematics(model, data, q)
            for j in range(model.njoints):
                assert np.allclose(F[j], data.oMi[j].homogeneous, atol=1e-12)


def test_the_batched_boxes_are_the_boxes_of_each_scene(world):
    """The world boxes of many scenes at once (Certifier.run's) bound the same pairs
    as pair_gaps does scene by scene: the same gaps for the links, the tool and the
    slider, at least as large for the cable's capsules (their axis's box grown by the
    radius), and never above the pair's exact distance."""
    from tamp_tether.world.collision import Attached

    coll = world.collision.exact()
    rng = np.random.default_rng(9)
    chain = ChainBounds(world.kin.model)
    qs, scenes = [], []
    for _ in range(12):
        q, _ = _random_move(world, rng, 0.0)
        T_tool = np.eye(4)
        T_tool[:3, 3] = rng.uniform([0.3, -0.3, 0.8], [0.6, 0.3, 1.1])
        p0 = T_tool[:3, 3] + [0.0, 0.0, 0.05]
        p1 = p0 + rng.uniform([-0.1, -0.1, 0.2], [0.1, 0.1, 0.4])
        src = np.array([0.7, 0.0, 1.8])
        scenes.append(Scene(tool=T_tool, slider=Attached("assistant.larm", np.eye(4)),
                            cable=((p0, p1), (p1 + [0.0, 0.0, 0.03], src))))
        qs.append(q)
    frames = chain.frames(np.array(qs))
    lo, hi = coll.world_boxes_many(frames, scenes)
    kinds = dict(coll.body_kinds())
    names = [n for n, _ in coll.body_kinds()]
    pa, pb, _ = coll.pair_table()
    for k, (q, scene) in enumerate(zip(qs, scenes, strict=True)):
        pairs, gap = coll.pair_gaps(q, scene)
        batched = coll.box_gaps(lo[k], hi[k], pairs)
        cable = np.array([kinds[names[pa[x]]] == "cable" or kinds[names[pb[x]]] == "cable"
                          for x in pairs])
        assert np.allclose(batched[~cable], gap[~cable], atol=1e-9)
        assert np.all(batched[cable] >= gap[cable] - 1e-9)
        near = pairs[batched < 0.05]
        exact = coll.pair_distances(q, scene, near)
        assert np.all(coll.box_gaps(lo[k], hi[k], near) <= np.maximum(exact, 0.0) + 1e-9)


def test_the_first_move_of_a_run_is_certified_on_its_own(world):
    """A run whose first move goes through a contact and whose second comes back: the
    run's first move (bounded with the movers of the run's edge) is certified as the
    move it is, not as a straight move from the first sample to a later one."""
    coll = world.collision.exact()
    q_a, q_b = _through_contact(world, np.random.default_rng(11), coll)
    cert = _run_of(world, coll, [q_a, q_b, *(_wiggled(world, q_a, k) for k in range(10))])
    assert cert.out.uncertified
    assert cert.out.uncertified[0][0] == 0.0  # the move from the first sample
    for t_a, t_b, *_ in cert.out.uncertified:
        assert 0.0 <= t_a < t_b <= 0.2 + 1e-9


def test_a_planted_2_mm_graze_between_clear_samples_is_caught(scenario):
    """A 2 cm box planted where the master's right hand, turning 0.4 rad about its
    shoulder, passes 2 mm into it between two samples that are both clear: the
    sampled check at those samples finds nothing, the certified check flags the move
    (the hand against the box) with a figure at most the graze's depth."""
    import dataclasses

    from tamp_tether.scenario.schema import Pose, Shape
    from tamp_tether.world import build_world

    base = build_world(scenario)
    j0 = base.kin.arms["master.rarm"].q_index[0]
    q_a, q_b = base.home.copy(), base.home.copy()
    q_a[j0] += 0.2
    q_b[j0] += 0.6
    joint, centre, _ = base.collision.body_balls()["master/rarm_hand"]
    F = ChainBounds(base.kin.model).frames(np.array([q_a, (q_a + q_b) / 2, q_b]))
    p = [T[joint, :3, :3] @ centre + T[joint, :3, 3] for T in F]
    out = p[1] - (p[0] + p[2]) / 2  # away from the arc's chord
    out /= np.linalg.norm(out)
    taus = np.linspace(0.0, 1.0, 201)

    def planted(offset):
        box = Shape(shape="box", size=(0.02, 0.02, 0.02), name="graze",
                    pose=Pose(xyz=tuple(float(x) for x in p[1] + offset * out)))
        workcell = dataclasses.replace(scenario.workcell,
                                       obstacles=(*scenario.workcell.obstacles, box))
        world = build_world(dataclasses.replace(scenario, workcell=workcell))
        coll = world.collision.exact()
        return world, coll, min(coll.clearance((1 - t) * q_a + t * q_b).distance
                                for t in taus)

    lo, hi = 0.0, 0.3  # the box's offset: deeper than 2 mm at lo, shallower at hi
    for _ in range(12):
        mid = (lo + hi) / 2
        if planted(mid)[2] < -0.002:
            lo = mid
        else:
            hi = mid
    world, coll, deepest = planted(hi)
    assert -0.0025 <= deepest <= -0.0015
    assert not coll.in_collision(q_a) and not coll.in_collision(q_b)  # the samples: clear
    cert = _certifier(world)
    cert.interval(cert.probe(0.0, q_a, ()), cert.probe(1.0, q_b, ()), Movers())
    assert any({a, b} == {"master/rarm_hand", "obstacle/graze"}
               for *_, a, b in cert.out.uncertified)
    assert cert.out.minimum["robot_environment"] <= deepest + 1e-9
