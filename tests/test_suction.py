"""The paper's pulley experiment: a block picked by a suction cup whose vacuum tube is
the cable, stacked on another block; and the variant that hands the block from the
right cup to the left one. The tube leaves the right cup, not the block."""

import numpy as np
import pytest

from conftest import SCENARIOS
from tamp_tether.export.planfile import plan_to_dict
from tamp_tether.scenario import load_scenario
from tamp_tether.solve import AMS_SAMPLE_STEP, CABLE_CARRY, SolveOptions, solve
from tamp_tether.task.actions import Handover
from tamp_tether.task.trajectory import walk
from tamp_tether.timing.schedule import time_plan
from tamp_tether.validate import validate_plan
from tamp_tether.world.collision import Scene

pytestmark = pytest.mark.slow

STACK = SCENARIOS / "pulley" / "suction_stack.yaml"
HANDOVER = SCENARIOS / "pulley" / "suction_handover.yaml"


def _solved(path):
    sc = load_scenario(path)
    sol = solve(sc)
    return sc, sol, plan_to_dict(sol, time_plan(sol))


@pytest.fixture(scope="module")
def stack():
    return _solved(STACK)


@pytest.fixture(scope="module")
def handover():
    return _solved(HANDOVER)


def _samples(sol):
    """The master's samples, as Alg. 1 walked them."""
    return list(walk(sol.world, sol.task.actions, sol.task.q_start, sol.task.T_tool_start,
                     sol.task.grasps, max_step=AMS_SAMPLE_STEP))


def _cup_attach(world, q):
    return world.attach_frame(q, np.eye(4))[:3, 3]  # the tool pose plays no part


def test_the_stack_solves_validates_and_ends_on_the_lower_block(stack):
    sc, sol, plan = stack
    assert sol.status == "success"
    report = validate_plan(sc, plan)
    assert report.ok, report.summary()
    # the block ends where the scenario stacks it, resting on nothing but the lower block
    lower = next(o for o in sc.workcell.obstacles if o.name == "lower_block")
    top = lower.pose.xyz[2] + lower.size[2] / 2
    T_end = np.asarray(plan["samples"][-1]["T_world_tool"])
    assert np.allclose(T_end, sc.tool_pose("stacked"), atol=1e-6)
    assert T_end[2, 3] - sc.tool.shapes[0].size[2] / 2 == pytest.approx(top + 0.002)
    # the pulley wound and paid out the tube as the cup moved
    kinds = {e["kind"] for e in plan["gadget"]["events"]}
    assert {"wind", "unwind"} <= kinds


def test_the_tube_leaves_the_cup_not_the_block(stack):
    """At every slider step the cable starts at the cup's fitting (FK of the right arm),
    also while the hand moves to the block and after it let go of it."""
    _, sol, plan = stack
    w = sol.world
    assert w.cable_end.arm == "master.rarm"
    samples = _samples(sol)
    by_index = {s.index: s for s in samples}
    free = 0
    for st in plan["assistant"]["samples"]:
        s = by_index[st["master_sample"]]
        assert np.allclose(st["cable"][0], _cup_attach(w, s.q), atol=1e-5)
        free += not s.holders
    assert free > 0  # some steps with the block not in the hand (approach, after release)
    # the fitting is not on the block: away from it by more than the block's half-diagonal
    s = next(s for s in samples if s.holders)
    d = np.linalg.norm(_cup_attach(w, s.q) - s.T_world_tool[:3, 3])
    assert d > 0.05 * np.sqrt(3) / 2


def test_the_cable_is_not_checked_against_the_cup_it_leaves(stack):
    _, sol, _ = stack
    w = sol.world
    q = w.home
    hand = w.kin.tcp_pose(q, "master.rarm")[:3, 3]
    other = w.kin.tcp_pose(q, "master.larm")[:3, 3]
    up = np.array([0.0, 0.0, 0.02])
    # a short cable piece through the right cup touches nothing; through the left, the cup
    assert w.collision.segment_contacts(q, Scene(), hand - up, hand + up) == []
    assert any("larm" in b or "LARM" in b
               for b in w.collision.segment_contacts(q, Scene(), other - up, other + up))


def test_tms_alone_lets_the_tube_touch_the_master(stack):
    """The paper's comparison: without the assistant the tube, straight from the cup to
    the pulley, runs into the master's own arm (Fig. 11 b)."""
    sc, _, _ = stack
    sol = solve(sc, SolveOptions(method="tms"))
    assert sol.status == "cable_collision"
    assert any(b.startswith("master/") for h in sol.cable.hits for b in h.bodies)
    assert not sol.cable.releases_under_tension  # the tube does not pull on the block


def test_the_handover_variant_hands_the_block_to_the_left_cup(handover):
    sc, sol, plan = handover
    assert sol.status == "success"
    assert validate_plan(sc, plan).ok
    hand = [a for a in sol.actions if isinstance(a, Handover)]
    assert len(hand) == 1 and (hand[0].from_arm, hand[0].to_arm) == ("master.rarm",
                                                                     "master.larm")
    # the goal is out of the right arm's reach: the left arm stacks the block
    assert sol.actions[-1].arm == "master.larm"
    # after the handover the tube still follows the right cup, not the block in the left
    w = sol.world
    by_index = {s.index: s for s in _samples(sol)}
    after = [st for st in plan["assistant"]["samples"]
             if by_index[st["master_sample"]].holders == frozenset({"master.larm"})]
    assert after
    for st in after:
        q = by_index[st["master_sample"]].q
        assert np.allclose(st["cable"][0], _cup_attach(w, q), atol=1e-5)


@pytest.mark.parametrize("which", ["stack", "handover"])
def test_the_tube_leaves_upwards_in_every_move_of_its_hand(which, request):
    """With the tube on the right cup, every move of that hand (free, approach, carry,
    depart) keeps the tube's exit within the carry limit of the vertical (free moves of
    that hand are planned under the limit too, not only the carries)."""
    _, sol, _ = request.getfixturevalue(which)
    limit = np.degrees(CABLE_CARRY.max_exit_tilt)
    tilts = [np.degrees(np.arccos(np.clip(sol.world.attach_frame(s.q, s.T_world_tool)[2, 2],
                                          -1, 1))) for s in _samples(sol)]
    assert max(tilts) <= limit + 1.0, max(tilts)
