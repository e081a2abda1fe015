"""The assistant moving while the master does: tied free-hand moves and handed-over
slider transitions are checked, not assumed."""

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


def test_transitions_handed_to_earlier_samples_shorten_the_plan(solutions, monkeypatch):
    """With the transitions spread over the samples before them the master stops less
    often and the plan is shorter, and it still validates clean."""
    import tamp_tether.solve as solve_mod
    from tamp_tether.export.planfile import plan_to_dict
    from tamp_tether.timing.schedule import time_plan
    from tamp_tether.validate import validate_plan

    blended = solutions["iii"]
    monkeypatch.setattr(solve_mod, "blend_transitions", lambda ams, plan, samples, held: plan)
    sc = blended.scenario
    raw = solve_mod.solve(sc)
    n_trans = [sum(st.transition for st in s.assistant.steps) for s in (raw, blended)]
    assert n_trans[1] < n_trans[0]
    t_raw, t_blend = time_plan(raw), time_plan(blended)
    assert t_blend.moves < t_raw.moves and t_blend.duration < t_raw.duration
    assert validate_plan(sc, plan_to_dict(blended, t_blend)).ok
