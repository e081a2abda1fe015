"""The assistant moving while the master does: tied free-hand moves and handed-over
slider transitions are checked, not assumed."""

import numpy as np
import pytest

from tamp_tether.cable.ams import AMSPlanner
from tamp_tether.cable.checks import CableChecks
from tamp_tether.cable.lockstep import _Tie
from tamp_tether.gadgets.registry import load_gadget
from tamp_tether.geometry import along_joint_path
from tamp_tether.solver import AMS_SAMPLE_STEP
from tamp_tether.task.trajectory import walk


@pytest.mark.tasks("i")
def test_a_tied_move_through_a_collision_is_refused(solutions):
    sol = solutions["i"]
    h = next(h for h in sol.holds if h.lead)
    w, sc, task = sol.world, sol.scenario, sol.task
    gadget = load_gadget(sc.gadget.type, dict(sc.gadget.params), sc.source)
    ams = AMSPlanner(CableChecks(w, gadget, np.random.default_rng(0)))
    samples = list(walk(w, task.actions, task.q_start, task.T_tool_start, task.grasps,
                        max_step=AMS_SAMPLE_STEP))
    tie = _Tie(ams.checks, sol.assistant, samples)
    rows = h.hold.segments[0].path
    assert tie._free(h.lead, rows)  # what the planner tied passes the check again
    # the same move with the free hand swung, half way, into a colliding configuration
    arm = w.kin.arms[sol.assistant.free_arm]
    k = len(h.lead) // 2
    mid = h.lead[k]
    rng = np.random.default_rng(1)
    for _ in range(2000):
        q_bad = rng.uniform(arm.lower, arm.upper)
        q = samples[mid].q.copy()
        q[arm.q_index] = q_bad
        if w.collision.in_collision(q):
            break
    else:
        raise AssertionError("no colliding configuration of the free arm found")
    detour = along_joint_path(np.vstack([rows[0], q_bad, rows[-1]]), np.linspace(0, 1, len(h.lead)))
    detour[k] = q_bad  # the bad configuration itself is a row, at that sample
    assert not tie._free(h.lead, detour)


@pytest.mark.tasks("iii")
def test_transitions_handed_to_earlier_samples_shorten_the_plan(solutions):
    """On one master plan: Alg. 1's slider plan, and the same with its transitions
    spread over the samples before them. The blended one has fewer transition steps,
    the master stops less often and the plan (master and slider) is shorter; every
    blended step is re-checked like the planner's own (tests/test_four_arm.py)."""
    from dataclasses import replace

    from tamp_tether.cable.blend import blend_transitions
    from tamp_tether.cable.hold import HoldTest, held_flags, hold_windows
    from tamp_tether.timing.schedule import time_plan

    sol = solutions["iii"]
    w, sc, task = sol.world, sol.scenario, sol.task
    gadget = load_gadget(sc.gadget.type, dict(sc.gadget.params), sc.source)
    ams = AMSPlanner(CableChecks(w, gadget, np.random.default_rng(0)))
    samples = list(walk(w, task.actions, task.q_start, task.T_tool_start, task.grasps,
                        max_step=AMS_SAMPLE_STEP))
    windows = hold_windows(task.actions)
    held = held_flags(samples, windows)
    test = HoldTest(ams.checks).use(samples, windows)
    raw = ams.plan(samples, task.q_start, held, hold_ok=test)
    blended = blend_transitions(ams.checks, raw, samples, held)
    n_trans = [sum(st.transition for st in p.steps) for p in (raw, blended)]
    assert n_trans[1] < n_trans[0]
    # the master and the slider alone (no holds): the same master plan in both
    t_raw, t_blend = (time_plan(replace(sol, assistant=p, holds=(), actions=task.actions))
                      for p in (raw, blended))
    assert t_blend.moves < t_raw.moves and t_blend.duration < t_raw.duration
