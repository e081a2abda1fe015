"""The free hand's moves tied to the master's samples are checked, not assumed."""

import numpy as np

from tamp_tether.cable.ams import AMSPlanner
from tamp_tether.cable.lockstep import _resample, _Tie
from tamp_tether.gadgets.registry import load_gadget
from tamp_tether.solve import AMS_SAMPLE_STEP
from tamp_tether.task.trajectory import walk


def test_a_tied_move_through_a_collision_is_refused(solutions):
    sol = solutions["i"]
    h = next(h for h in sol.holds if h.lead)
    w, sc, task = sol.world, sol.scenario, sol.task
    gadget = load_gadget(sc.gadget.type, dict(sc.gadget.params), sc.source)
    ams = AMSPlanner(w, gadget, np.random.default_rng(0))
    samples = list(walk(w, task.actions, task.q_start, task.T_tool_start, task.grasps,
                        max_step=AMS_SAMPLE_STEP))
    tie = _Tie(ams, sol.assistant, samples)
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
    detour = _resample(np.vstack([rows[0], q_bad, rows[-1]]), len(h.lead))
    detour[k] = q_bad  # the bad configuration itself is a row, at that sample
    assert not tie._free(h.lead, detour)
