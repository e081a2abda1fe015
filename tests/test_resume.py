"""Alg. 1 after a master replan: it resumes from the state its inputs still give."""

from dataclasses import replace

import numpy as np
import pytest

from tamp_tether.cable.ams import AMSPlanner, AssistantFailed
from tamp_tether.cable.checks import CableChecks, Check
from tamp_tether.cable.resume import digests
from tamp_tether.cable.slider import AMSOptions
from tamp_tether.gadgets import load_gadget
from tamp_tether.task.trajectory import Sample

LOOKAHEAD = 3


def _lifting(world, scenario, n, per_action=5, turn_from=None):
    """The tool rises 1 cm per sample above its start (an action every ``per_action``
    samples); from sample ``turn_from`` on it rises faster (1.5 cm per sample)."""
    T0 = scenario.tool_pose("start")
    out = []
    p = T0[:3, 3].copy()
    for k in range(n):
        T = T0.copy()
        if k:
            p = p + np.array([0.0, 0.0, 0.015 if turn_from is not None and k >= turn_from
                              else 0.01])
        T[:3, 3] = p
        out.append(Sample(k, k // per_action, 0, world.home, T, frozenset(), "free"))
    return out


def _planner(world, scenario, checks=CableChecks):
    gadget = load_gadget(scenario.gadget.type, dict(scenario.gadget.params), scenario.source)
    return AMSPlanner(checks(world, gadget, np.random.default_rng(0),
                             replace(AMSOptions(), lookahead=LOOKAHEAD)))


def test_digests_tell_which_states_a_change_leaves_alone(world, scenario):
    a = _lifting(world, scenario, 30)
    b = _lifting(world, scenario, 30, turn_from=20)
    da, db = digests(a, [False] * 30, LOOKAHEAD), digests(b, [False] * 30, LOOKAHEAD)
    assert da.first_difference(db) == 20
    # the state before k looks at samples up to k - 1 + LOOKAHEAD
    assert [da.key(k) == db.key(k) for k in range(30)] == [k - 1 + LOOKAHEAD < 20
                                                          for k in range(30)]
    # a hold window after sample k-1: the state before k depends on all of it
    held = [10 <= k < 18 for k in range(30)]
    dh = digests(a, held, LOOKAHEAD)
    assert dh.depends[10] == 17 and dh.depends[9] == 8 + LOOKAHEAD
    # one sample shorter: the states whose look-ahead reaches the end are others
    short = digests(a[:29], [False] * 29, LOOKAHEAD)
    assert short.first_difference(da) == 29
    assert [short.key(k) == da.key(k) for k in range(29)] == [k - 1 + LOOKAHEAD < 28
                                                             for k in range(29)]


def test_a_resumed_run_plans_what_a_fresh_one_plans(world, scenario):
    """The master's plan changes from sample 20 on: the planner that ran the first
    plan resumes and gives the plan a fresh planner gives, evaluating fewer samples:
    the 17 before the first state the change reaches (the runs then do the same work,
    a bridge over a dead end included)."""
    first = _lifting(world, scenario, 30)
    second = _lifting(world, scenario, 30, turn_from=20)
    warm = _planner(world, scenario)
    warm.plan(first, world.home)
    before = warm.evaluated
    resumed = warm.plan(second, world.home)
    fresh_planner = _planner(world, scenario)
    fresh = fresh_planner.plan(second, world.home)
    assert warm.evaluated - before == fresh_planner.evaluated - (20 - LOOKAHEAD)
    assert fresh_planner.evaluated >= 30 - (20 - LOOKAHEAD)
    assert resumed.grasp == fresh.grasp and len(resumed.steps) == len(fresh.steps)
    for r, f in zip(resumed.steps, fresh.steps, strict=True):
        assert (r.sample, r.transition, r.candidate) == (f.sample, f.transition, f.candidate)
        np.testing.assert_array_equal(r.q_arm, f.q_arm)
        np.testing.assert_array_equal(r.cable, f.cable)


class _StuckFrom(CableChecks):
    """Nothing passes (not even reuse) from sample ``k`` on, for every grasp."""

    k = 10**9

    def check(self, s_pt, sample, g, q_warm, q_arm=None, **kw):
        if sample.index >= self.k:
            return Check(False, "forced")
        return super().check(s_pt, sample, g, q_warm, q_arm=q_arm, **kw)


def test_stuck_in_the_changed_action_runs_again_from_a_random_first_pose(world, scenario):
    ams = _planner(world, scenario, _StuckFrom)
    used = ams.plan(_lifting(world, scenario, 30), world.home).grasp.index
    ams.checks.k = 21  # in action 4, where the second plan starts to differ
    before = ams.evaluated
    with pytest.raises(AssistantFailed) as err:
        ams.plan(_lifting(world, scenario, 30, turn_from=20), world.home)
    assert err.value.sample == 21
    # the grasp that ran: resumed at 17 (stuck at 21), then afresh from 0 (stuck at 21);
    # the others had not run: from 0. A grasp whose slider has to move near the end
    # sees the forced dead end up to LOOKAHEAD samples early (a new candidate must be
    # good for the samples it looks ahead at).
    others = [m for g, m in ams.memo.items() if g != used]
    assert others
    assert ams.memo[used].failed_at == 21
    assert all(21 - LOOKAHEAD <= m.failed_at <= 21 for m in others)
    assert ams.evaluated - before == (21 - 17 + 1) + 22 + sum(m.failed_at + 1 for m in others)
    assert ams.memo[used].restarts == 1
    assert all(m.restarts == 0 for g, m in ams.memo.items() if g != used)
    # the same inputs again: the same dead end, nothing evaluated
    before = ams.evaluated
    with pytest.raises(AssistantFailed):
        ams.plan(_lifting(world, scenario, 30, turn_from=20), world.home)
    assert ams.evaluated == before


def test_stuck_after_the_changed_action_keeps_the_resumed_state(world, scenario):
    ams = _planner(world, scenario, _StuckFrom)
    ams.plan(_lifting(world, scenario, 30), world.home)
    ams.checks.k = 27  # action 5: the change starts in action 4
    before = ams.evaluated
    with pytest.raises(AssistantFailed):
        ams.plan(_lifting(world, scenario, 30, turn_from=20), world.home)
    assert ams.evaluated - before == (27 - 17 + 1) + (len(ams.memo) - 1) * 28
    assert all(m.restarts == 0 for m in ams.memo.values())


def test_a_dead_end_before_the_change_is_not_entered_again(world, scenario):
    """Every grasp is stuck at sample 8 (action 1); the master's next plan differs from
    sample 20 on (action 4), past what that dead end depends on (sample 8, the
    bridges' 8 samples and the one after them): the same failure, nothing evaluated
    again. A plan that
    differs from sample 12 on (within it) runs the grasps again."""
    ams = _planner(world, scenario, _StuckFrom)
    ams.checks.k = 8
    with pytest.raises(AssistantFailed) as first:
        ams.plan(_lifting(world, scenario, 30), world.home)
    assert first.value.sample == 8
    assert all(m.failed_at == 8 and m.fail_upto == 17 for m in ams.memo.values())
    before = ams.evaluated
    with pytest.raises(AssistantFailed) as again:
        ams.plan(_lifting(world, scenario, 30, turn_from=20), world.home)
    assert ams.evaluated == before
    assert (again.value.sample, str(again.value)) == (8, str(first.value))
    with pytest.raises(AssistantFailed):
        ams.plan(_lifting(world, scenario, 30, turn_from=12), world.home)
    assert ams.evaluated > before


def test_no_hold_from_the_slider_before_a_window_stops_alg1_there(world, scenario):
    """The cable is held from sample 12 to 17 (actions 2-3), and the hold test refuses
    every slider pose: Alg. 1 stops at sample 11 with each grasp, the failure names the
    window's first action as a failed grab, and no sample after it is evaluated."""
    ams = _planner(world, scenario)
    rising = _lifting(world, scenario, 30, per_action=6)
    # the tool stands still (where it was at sample 11) while the cable is held
    samples = [rising[k] if k < 12 else
               replace(rising[k], T_world_tool=rising[11 if k < 18 else k - 6].T_world_tool)
               for k in range(30)]
    held = [12 <= k < 18 for k in range(30)]
    asked = []

    def refuse(k, g, q, cable):
        asked.append(k)
        return False

    with pytest.raises(AssistantFailed) as err:
        ams.plan(samples, world.home, held, hold_ok=refuse)
    assert (err.value.sample, err.value.action, err.value.grab) == (11, 2, True)
    assert "no slider pose from which the free hand can hold the cable" in str(err.value)
    assert set(asked) == {11}
    assert ams.evaluated == 12 * len(ams.memo)
    # the same plan with a hold test that accepts: through every sample
    ok = _planner(world, scenario).plan(samples, world.home, held, hold_ok=lambda *a: True)
    assert {s.sample for s in ok.steps} == set(range(30))


def test_another_start_configuration_leaves_no_state_to_resume(world, scenario):
    a = _lifting(world, scenario, 10)
    q = world.home.copy()
    q[world.kin.arms["assistant.larm"].q_index] += 0.1
    one, other = (digests(a, [False] * 10, LOOKAHEAD, s) for s in (world.home, q))
    assert one.first_difference(other) == 0
    assert all(one.key(k) != other.key(k) for k in range(1, 10))


def test_a_state_a_bridge_chose_is_resumed_only_while_its_dead_end_is_unchanged(world,
                                                                                 scenario):
    """A bridge (the slider moved back before a dead end at a later sample) makes the
    states it chose depend on that sample too: a replan that changes it resumes
    before them."""
    from tamp_tether.cable.resume import Marks

    a = _lifting(world, scenario, 30)
    b = _lifting(world, scenario, 30, turn_from=20)
    da, db = (digests(s, [False] * 30, LOOKAHEAD, world.home) for s in (a, b))
    state = (0, world.home, None, 0)
    assert Marks(da, states=[state] * 30).resume_point(db) == 20 - LOOKAHEAD
    bridged = Marks(da, states=[state] * 30, upto={16: 21, 17: 21})
    assert bridged.resume_point(db) == 15
    assert bridged.resume_point(da) == 29  # the same inputs: everything resumes
