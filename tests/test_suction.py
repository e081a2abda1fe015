"""The paper's pulley experiment: a block picked by a suction cup whose vacuum tube is
the cable, stacked on another block; and the variant that hands the block from the
right cup to the left one. The tube leaves the right cup, not the block."""

import itertools
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import SCENARIOS
from tamp_tether.cable.ends import TRIM_TOOL, WINDING_SLACK
from tamp_tether.errors import PlanningFailed, ScenarioError
from tamp_tether.export.planfile import plan_to_dict
from tamp_tether.scenario import load_scenario
from tamp_tether.solver import SolveOptions, assistant_samples, solve
from tamp_tether.task.actions import Handover
from tamp_tether.task.ground import CABLE_CARRY
from tamp_tether.timing.schedule import time_plan
from tamp_tether.validator import validate_plan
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
    return assistant_samples(sol.world, sol.task)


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


def test_the_tube_is_checked_against_its_own_cup_beyond_the_fitting(stack):
    """The tube's first centimetres are trimmed where it leaves the fitting; the rest is
    checked against everything, its own cup and wrist included."""
    _, sol, _ = stack
    w = sol.world
    q = w.home
    T_att = w.attach_frame(q, np.eye(4))
    t, z = T_att[:3, 3], T_att[:3, 2]
    # along the exit, from the end of the trimmed zone: clear
    assert w.collision.segment_contacts(q, Scene(), t + TRIM_TOOL * z, t + 0.2 * z) == []
    # through the cup it leaves (along the cup's axis): the cup
    T_tcp = w.kin.tcp_pose(q, "master.rarm")
    tip, back = T_tcp[:3, 3], T_tcp[:3, 3] - 0.1 * T_tcp[:3, 2]
    assert "master/rarm_hand" in w.collision.segment_contacts(q, Scene(), tip, back)


def test_tms_alone_is_judged_against_the_tube(stack):
    """The paper's comparison: the master alone makes none of the motor commands its
    moving tube needs (the tube goes slack or over-extends), so its plan is Δ."""
    sc, _, _ = stack
    sol = solve(sc, SolveOptions(method="tms"))
    assert sol.status == "cable_collision" and sol.cable.uncommanded > 0


def _with_balancer(tmp_path, cable_on_cup: bool):
    """The stack with a balancer instead of the pulley (it pulls on what its cable is
    fixed to), the cable on the cup or, for comparison, on the block."""
    p = tmp_path / f"balancer_{cable_on_cup}.yaml"
    text = (f"extends: {STACK}\n"
            "gadget: {type: balancer, anchor: [0.70, 0.0, 1.80], tension: 10.0}\n")
    if not cable_on_cup:
        text += ("tool: {cable_attach: {xyz: [0, 0, 0.025]}}\n"
                 "cable: {hand: null}\n")
    p.write_text(text)
    return load_scenario(p)


def test_a_cable_on_the_cup_does_not_pull_on_the_block_it_lets_go(tmp_path):
    """Placing the block is under tension only when the balancer's cable is fixed to
    the block; with the cable on the cup the four-arm plan needs no tension hold."""
    on_block = solve(_with_balancer(tmp_path, False), SolveOptions(method="tms"))
    assert on_block.cable.releases_under_tension  # the control: the cable pulls the block
    on_cup = solve(_with_balancer(tmp_path, True), SolveOptions(method="tms"))
    assert on_cup.cable.releases_under_tension == ()
    sc = _with_balancer(tmp_path, True)
    sol = solve(sc)
    assert sol.status == "success" and sol.n_holds == 0
    report = validate_plan(sc, plan_to_dict(sol, time_plan(sol)))
    assert report.ok, report.summary()  # and the validator asks for no hold either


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


def test_the_slider_steps_change_the_tube_by_at_most_the_slack(stack, handover):
    """The pulley's commands are made at slider steps, so no step may change the tube's
    length by more than the slack the validator allows between commands (a blended
    transition once moved the slider 12 cm in one step: the validator then found the
    tube 8 cm slack mid-step)."""
    for _, _, plan in (stack, handover):
        lengths = [float(np.sum(np.linalg.norm(np.diff(np.asarray(st["cable"]), axis=0),
                                               axis=1)))
                   for st in plan["assistant"]["samples"]]
        assert max(abs(b - a) for a, b in itertools.pairwise(lengths)) <= WINDING_SLACK + 1e-9


def _variant(tmp_path, name, text):
    p = tmp_path / f"{name}.yaml"
    p.write_text(f"extends: {STACK}\n{text}")
    return load_scenario(p)


def test_a_home_with_the_tube_tilted_is_refused_with_the_reason(tmp_path):
    """Every move of the cup's hand keeps the tube's exit within 20 deg of the vertical;
    from the model's home (cup pointing forward) no move can start: one clear line."""
    import subprocess
    import sys

    sc = _variant(tmp_path, "tilted", "robots:\n  master:\n    home: {RARM_JOINT0: -0.261799,"
                  " RARM_JOINT1: 0, RARM_JOINT2: -2.495821, RARM_JOINT3: 0, RARM_JOINT4: 0,"
                  " RARM_JOINT5: 0}\n")
    with pytest.raises(PlanningFailed, match=r"deg from the vertical at the home pose"):
        solve(sc)
    out = subprocess.run([sys.executable, "-m", "tamp_tether.cli", "check", sc.source],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 1 and "cable: PROBLEM" in out.stdout


def test_cms_with_the_tube_on_the_slider_hand_is_bad_input(tmp_path):
    sc = _variant(tmp_path, "left", "cable: {hand: {arm: larm, attach: {xyz: [0, 0, -0.06]}}}\n")
    with pytest.raises(ScenarioError) as err:
        solve(sc, SolveOptions(method="cms"))
    assert err.value.key == "cable.hand.arm"


def test_a_stuck_handover_costs_the_grasp_pair_not_the_pose(handover):
    """With the tube on a hand, whether the slider can follow a handover depends on the
    hands' grasps, not on where the block is: the replan avoids that pair only."""
    from collections import Counter

    from tamp_tether.solver import _add_trouble

    _, sol, _ = handover
    graph = SimpleNamespace(world=sol.world, poses={"h": SimpleNamespace(kind="air")},
                            trouble=Counter(), trouble_at=Counter())
    edge = (("h", 1, "master.rarm"), ("h", 2, "master.larm"))
    _add_trouble(graph, edge)
    assert graph.trouble == {edge: 1} and not graph.trouble_at


def test_the_carry_limits_look_at_the_hand_the_tube_leaves(stack):
    """The tube's exit limit binds the right hand (the tube's) and not the left one; the
    tool must still stay over the table for both."""
    from tamp_tether.task.ground import carry_test

    _, sol, _ = stack
    w = sol.world
    why = carry_test(w, CABLE_CARRY)
    q = w.home
    rarm = w.kin.arms["master.rarm"]
    q[rarm.q_index] = w.kin.model_home[rarm.q_index]  # the cup pointing forward: tilted
    T_over = np.eye(4)
    T_over[:3, 3] = (0.45, 0.0, 1.1)
    assert why(q, T_over, "master.rarm") == "cable exit tilted"
    assert why(q, T_over, "master.larm") == ""
    T_off = T_over.copy()
    T_off[1, 3] = 0.58  # 2 cm inside the table's edge, the margin is 10 cm
    assert why(w.home, T_off, "master.larm") == "tool off the table"


def test_a_transition_at_the_start_becomes_the_slider_first_pose(stack):
    """Alg. 1 moves the slider on its own right after the stack's start; the assistant
    may as well start where that move ends (it gets to its first pose before the plan
    begins): the blended plan has no transition there, the slider holds that pose from
    sample 0 on, and every such step passes the checks of a kept pose again."""
    from tamp_tether.cable.ams import AMSPlanner
    from tamp_tether.cable.blend import blend_transitions
    from tamp_tether.cable.checks import CableChecks
    from tamp_tether.gadgets.registry import scenario_gadget

    sc, sol, _ = stack
    samples = _samples(sol)
    held = [False] * len(samples)
    # Alg. 1's first pose is an IK with random restarts: the first seed of its stream
    # whose plan makes that move (there is one among the first few)
    for seed in range(8):
        checks = CableChecks(sol.world, scenario_gadget(sc), np.random.default_rng(seed))
        raw = AMSPlanner(checks).plan(samples, sol.task.q_start, held)
        k = min((st.sample for st in raw.steps if st.transition), default=len(samples))
        if k <= 1:
            break
    assert k <= 1, "no seed of the first eight moves the slider on its own at the start"
    blended = blend_transitions(checks, raw, samples, held)
    assert not any(st.transition for st in blended.steps if st.sample <= k)
    final = next(st for st in raw.steps if st.sample == k and not st.transition)
    g = raw.grasp
    for st in blended.steps[:k + 1]:
        assert np.array_equal(st.q_arm, final.q_arm)
        s = samples[st.sample]
        q = checks.q_from(st, s, g)
        c = checks.check(st.slider, s, g, q, q_arm=st.q_arm, first=True, margin=False)
        assert c.ok, c.why
    # the transitions the blend keeps say why the master waits for them
    kept = [st for st in blended.steps if st.transition and st.wait_why]
    assert len(kept) == len({st.sample for st in blended.steps if st.transition})


def test_a_transition_the_joint_line_cannot_spread_moves_with_the_tool(stack, monkeypatch):
    """Where the slider's transition cannot be spread along its joint path (the line
    leaves the tool-slider distance or tilts the slider), it is moved with the tool:
    its offset from the cable exit turned from the one pose's to the other's, the
    arm by IK. The stack's blend makes such moves, and each of their steps is upright,
    at omega +- tolerance from the exit, and passes the checks of a reused pose with
    the sweep from the step before."""
    from tamp_tether.cable import blend
    from tamp_tether.cable.ams import AMSPlanner
    from tamp_tether.cable.checks import CableChecks
    from tamp_tether.gadgets.registry import scenario_gadget
    from tamp_tether.solver import AMS_SAMPLE_STEP
    from tamp_tether.task.trajectory import walk

    sc, sol, _ = stack
    checks = CableChecks(sol.world, scenario_gadget(sc), np.random.default_rng(0))
    # the master's path every 0.02 rad throughout (where the cup stays too, unlike the
    # solver's samples): the slider then meets a transition of this kind here
    t = sol.task
    samples = list(walk(sol.world, t.actions, t.q_start, t.T_tool_start, t.grasps,
                        max_step=AMS_SAMPLE_STEP))
    held = [False] * len(samples)
    ams = AMSPlanner(checks)
    # the paper's candidates only: carried rigidly with the cup, the slider then needs
    # transitions of this kind (with the cable's length kept it needs none here)
    ams.keep_length = False
    raw = ams.plan(samples, sol.task.q_start, held)
    followed = []
    follow = blend._follow

    def spy(checks, plan, samples, steps_at, held, lo, k):
        out, why = follow(checks, plan, samples, steps_at, held, lo, k)
        if out is not None:
            followed.append((lo, k, out, steps_at[lo - 1][-1], steps_at[k][-1]))
        return out, why

    monkeypatch.setattr(blend, "_follow", spy)
    result = blend.blend_transitions(checks, raw, samples, held)
    assert followed
    g = raw.grasp
    arm = sol.world.kin.arms[g.arm]
    by = result.by_sample()
    for lo, k, out, first, last in followed:
        assert [st.sample for st in out] == list(range(lo, k))
        prev = checks.q_from(first, samples[lo - 1], g)
        for st in out:
            s = samples[st.sample]
            q = checks.q_from(st, s, g)
            assert abs(sol.world.kin.tcp_pose(q, g.arm)[2, 0]) >= blend.UPRIGHT
            t = checks.attach(s)[0]
            assert abs(np.linalg.norm(st.slider - t) - checks.omega) <= checks.tol
            c = checks.check(st.slider, s, g, prev, q_arm=st.q_arm, margin=False)
            assert c.ok, c.why
            assert not checks.sweep_collides(prev, q, arm, checks.scene(s, g, c.cable))
            prev = q
        end = checks.q_from(last, samples[k], g)
        assert not checks.sweep_collides(prev, end, arm, checks.scene(samples[k], g, last.cable))
    # the last such move is in the plan, and no transition is left where it was
    lo, k, out, _, _ = followed[-1]
    assert all(by[st.sample] == [st] for st in out) and not any(x.transition for x in by[k])
