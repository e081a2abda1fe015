"""The robot's allowed-collision matrix (safety issue, part 1): the shipped SRDFs
disable only adjacent and always-colliding link pairs, the world checks every other
pair of a robot's links, and the torso shapes no longer hide the arms at home."""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from tamp_tether.world.collision import Scene

NEXTAGE = Path(__file__).resolve().parents[1] / "robots" / "nextage"


def _make_urdf():
    sys.path.insert(0, str(NEXTAGE))
    try:
        import make_urdf
    finally:
        sys.path.pop(0)
    return make_urdf


def _disabled(srdf: Path) -> dict[frozenset, str]:
    root = ET.parse(srdf).getroot()
    return {frozenset((e.get("link1"), e.get("link2"))): e.get("reason")
            for e in root.iter("disable_collisions")}


@pytest.mark.parametrize("urdf", ["robot.urdf", "robot_suction.urdf"])
def test_the_srdf_disables_adjacent_and_always_colliding_pairs_only(urdf):
    mk = _make_urdf()
    links, adjacent, hits, n = mk.link_pairs((NEXTAGE / urdf).read_text(), samples=400)
    disabled = _disabled(NEXTAGE / mk.SRDF_OF[urdf])
    for pair, reason in disabled.items():
        assert reason in ("Adjacent", "Always"), pair
        if reason == "Adjacent":
            assert tuple(sorted(pair, key=links.index)) in adjacent
        else:  # in collision in every one of 10 000 samples, so in these 400 too
            assert hits[tuple(sorted(pair, key=links.index))] == n
    assert {frozenset(p) for p in adjacent} <= set(disabled)
    # what the samples see: the torso against the upper arms is a real question now
    for arm in ("LARM", "RARM"):
        for link in ("J1", "J2", "J3"):
            share = hits[("CHEST", f"{arm}_{link}")] / n
            assert 0.0 < share < 1.0, (arm, link, share)
            assert frozenset(("CHEST", f"{arm}_{link}")) not in disabled


def test_the_world_checks_every_pair_the_srdf_does_not_disable(world):
    """Pinocchio's SRDF reader fed the world: per robot, a pair of its links is
    checked exactly when it is neither adjacent nor disabled."""
    mk = _make_urdf()
    _, adjacent, hits, _ = mk.link_pairs((NEXTAGE / "robot.urdf").read_text(), 1)
    disabled = set(_disabled(NEXTAGE / "robot.srdf"))
    a, b, _ = world.collision.pair_table()
    names = world.collision.body_names
    checked = {(names[i], names[j]) for i, j in zip(a, b, strict=True)}
    for role in ("master", "assistant"):
        for la, lb in hits:  # every non-adjacent pair of the robot's links
            pair = (f"{role}/{la}", f"{role}/{lb}")
            fixed = {la, lb} <= {"WAIST"}
            want = frozenset((la, lb)) not in disabled and not fixed
            assert (pair in checked or pair[::-1] in checked) == want, pair
        for la, lb in adjacent:
            pair = (f"{role}/{la}", f"{role}/{lb}")
            assert pair not in checked and pair[::-1] not in checked


def test_an_elbow_inside_the_chest_is_found(world):
    """The left arm turned across the front of the body, the elbow bent: upper arm and
    elbow are centimetres inside the chest. These pairs were never checked before (the
    torso boxes took them in at home)."""
    arm = world.kin.arms["master.larm"]
    q = world.home.copy()
    q[arm.q_index] = np.radians([-88.0, -45.0, -100.0, 0.0, 0.0, 0.0])
    found = {(c.body_a, c.body_b) for c in world.collision.contacts(q, Scene())}
    assert ("master/CHEST", "master/LARM_J2") in found
    a, b, _ = world.collision.pair_table()
    names = world.collision.body_names
    k = next(i for i, (x, y) in enumerate(zip(a, b, strict=True))
             if {names[x], names[y]} == {"master/CHEST", "master/LARM_J2"})
    assert world.collision.pair_distances(q, Scene(), np.array([k]))[0] < -0.02
    # and at home the arms hang clear of the torso
    assert not world.collision.contacts(world.home, Scene())


def test_the_arms_hang_clear_of_the_torso_at_the_model_home():
    """The model's own home (robot.yaml) is free of collisions with every pair the
    SRDF keeps checked, by 20 mm or more against the torso."""
    import pinocchio as pin

    urdf = (NEXTAGE / "robot.urdf").read_text()
    model = pin.buildModelFromXML(urdf)
    gm = pin.buildGeomFromUrdfString(model, urdf, pin.COLLISION)
    gm.addAllCollisionPairs()
    pin.removeCollisionPairsFromXML(model, gm, (NEXTAGE / "robot.srdf").read_text())
    q = pin.neutral(model)
    for name, v in {"LARM_JOINT0": 0.261799, "LARM_JOINT2": -2.495821,
                    "RARM_JOINT0": -0.261799, "RARM_JOINT2": -2.495821}.items():
        q[model.joints[model.getJointId(name)].idx_q] = v
    data, gd = model.createData(), gm.createData()
    pin.computeDistances(model, data, gm, gd, q)
    names = [g.name for g in gm.geometryObjects]
    for k, cp in enumerate(gm.collisionPairs):
        d = gd.distanceResults[k].min_distance
        pair = (names[cp.first], names[cp.second])
        assert d > 0.0, pair
        if pair[0].split("_")[0] in ("WAIST", "CHEST"):
            assert d > 0.019, pair


def test_the_planning_margins_count_a_close_pair_as_a_collision(scenario):
    """With margins (robots 10 mm apart, a robot's own links 5 mm), a configuration
    collides exactly when some pair is in contact or closer than its margin; the
    exact world (the validator's) sees contacts only."""
    from dataclasses import replace

    from tamp_tether.scenario.schema import ClearanceSpec
    from tamp_tether.world import build_world

    margins = ClearanceSpec(robot_robot=0.010, robot_self=0.005, robot_environment=0.0)
    world = build_world(replace(scenario, planner=replace(scenario.planner,
                                                          clearance=margins)))
    coll, exact = world.collision, world.collision.exact()
    assert coll.margins == {"robot_robot": 0.010, "robot_self": 0.005}
    assert exact.margins == {} and exact is not coll
    _, _, classes = coll.pair_table()
    margin = np.array([coll.margins.get(c, 0.0) for c in classes])
    rng = np.random.default_rng(3)
    arm = world.kin.arms["master.larm"]
    seen = {"close": 0, "contact": 0, "free": 0}
    for _ in range(400):
        q = world.home.copy()
        q[arm.q_index] = rng.uniform(arm.lower, arm.upper)
        pairs, _ = exact.pair_gaps(q, Scene())
        d = exact.pair_distances(q, Scene(), pairs)
        contact, close = bool((d <= 0.0).any()), bool((d < margin[pairs]).any())
        assert exact.in_collision(q, Scene()) == contact
        assert coll.in_collision(q, Scene()) == close
        seen["contact" if contact else "close" if close else "free"] += 1
    assert min(seen.values()) >= 10, seen


def test_the_shipped_default_margins(world):
    """The workcell plans with the default margins: the robots 10 mm apart, a robot's
    own links 3 mm, a robot and the table or an obstacle 1 mm (the collision world's),
    the cable 5 mm from anything at every slider pose (Alg. 1's)."""
    assert world.collision.margins == {"robot_robot": 0.010, "robot_self": 0.003,
                                       "robot_environment": 0.001}
    assert world.scenario.planner.clearance.cable == 0.005
    assert world.collision.exact().margins == {}


def test_a_pair_closer_at_home_keeps_its_home_distance_as_its_margin(scenario):
    """With a 30 mm margin on a robot's own links, the pairs closer at home (the arms
    hang 20-22 mm from the torso, the wrist is 22 mm from the forearm) keep their home
    distance less 1 mm as their margin (the plan says so); the home stays free, and
    the wrist turned 1.5 mm closer is a collision for the planner, not the validator."""
    from dataclasses import replace

    from tamp_tether.scenario.schema import ClearanceSpec
    from tamp_tether.world import build_world

    sc = replace(scenario, planner=replace(scenario.planner,
                                           clearance=ClearanceSpec(robot_self=0.03)))
    world = build_world(sc)
    exact = world.collision.exact()
    capped = {(a, b): m for a, b, m in world.collision.home_capped}
    pair = ("master/LARM_J3", "master/LARM_J5")
    a, b, _ = exact.pair_table()
    names = exact.body_names
    k = np.array([next(i for i, (x, y) in enumerate(zip(a, b, strict=True))
                       if (names[x], names[y]) == pair)])
    home_d = exact.pair_distances(world.home, Scene(), k)[0]
    assert capped[pair] == pytest.approx(home_d - 0.001)
    assert all(0.0 < m < 0.03 for m in capped.values())
    assert not world.collision.in_collision(world.home, Scene())
    # the smallest turn of the wrist (J4) that brings the pair 1.5 mm closer
    j4 = world.kin.q_index("master/LARM_JOINT4")
    q = world.home.copy()
    best = None
    for step in np.linspace(-0.3, 0.3, 601):
        q[j4] = world.home[j4] + step
        d = exact.pair_distances(q, Scene(), k)[0]
        if 0.0 < d < home_d - 0.0015 and (best is None or abs(step) < abs(best)):
            best = step
    assert best is not None
    q[j4] = world.home[j4] + best
    assert world.collision.in_collision(q, Scene())
    assert not exact.in_collision(q, Scene())
