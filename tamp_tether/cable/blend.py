"""Slider transitions while the master moves.

Where Alg. 1 finds no slider pose near the last one, it moves the slider to a
far candidate in small IK steps with the master standing at that sample (a
transition): the master has to stop there. Here the slider arm's joint path
through a transition (from where it is a few samples earlier, through Alg. 1's
transition steps, to the new pose) is spread over the master's samples just
before it, about ``BLEND_STEP`` of the slider arm per sample, so the slider
starts its move earlier and the master does not stop. The in-between
configurations are points on that joint path (interpolated between Alg. 1's
IK-solved steps, which are at most 0.25 rad apart), paired with other tool poses.

Each pairing must pass what Alg. 1 asks of a reused pose at that sample
(slider height, tool-slider distance ω ± tolerance, bends, the gadget's shape
check, collisions of everything incl. both cable segments), the slider arm's
sweep from the previous step (every ``AMSOptions.sweep_step`` rad), and keep
the slider within ``UPRIGHT`` of vertical, and, with a gadget that winds the
cable on command, change the cable's length by at most ``WINDING_SLACK`` per step
(commands are made at the steps, not within them). Samples the slider must keep (inside
a tension hold, the sample before one, the first sample, samples changed for
an earlier transition) are never used; a transition that cannot be spread
over the samples available stays as it was.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from tamp_tether.cable.checks import CableChecks
from tamp_tether.cable.slider import AssistantPlan, AssistantSample
from tamp_tether.geometry import along_joint_path, joint_arclength
from tamp_tether.task.trajectory import Sample

#: Largest joint change [rad] of the slider arm per master sample in a handed-over
#: transition (about the master's own step, so neither arm waits for the other).
BLEND_STEP = 0.03
#: The slider stays this upright at the in-between configurations (cosine of the
#: tilt of the hand's x axis from the vertical).
UPRIGHT = 0.999


def blend_transitions(checks: CableChecks, plan: AssistantPlan, samples: Sequence[Sample],
                      held: Sequence[bool]) -> AssistantPlan:
    """The plan with as many transitions as possible spread over the samples before
    them (``held``: per sample, the cable is held there, so the slider stays)."""
    steps_at = plan.by_sample()
    n = len(samples)
    keep = [bool(held[k]) or (k + 1 < n and bool(held[k + 1])) or k == 0 for k in range(n)]
    busy_until = 0  # samples before this one were changed or are a transition
    for k in range(n):
        steps = steps_at[k]
        if not any(st.transition for st in steps):
            continue
        new = _hand_over(checks, plan, samples, steps_at, keep, held, k, busy_until)
        if new is not None:
            for st in new:
                steps_at[st.sample] = [st]
            steps_at[k] = [steps[-1]]
        busy_until = k + 1
    out = tuple(st for k in range(n) for st in steps_at[k])
    return replace(plan, steps=out, min_clearance=min(st.clearance for st in out))


def _hand_over(checks: CableChecks, plan: AssistantPlan, samples, steps_at, keep, held, k: int,
               busy_until: int) -> list[AssistantSample] | None:
    """Slider steps for the samples before k that do the transition at k while the
    master moves (None when no such spread passes the checks)."""
    g = plan.grasp
    kin = checks.w.kin
    arm = kin.arms[g.arm]
    steps = steps_at[k]
    lo_limit = max(busy_until, 1)
    avail = 0
    while k - avail - 1 >= lo_limit and not keep[k - avail - 1]:
        avail += 1
    prev = steps_at[k - avail - 1][-1].q_arm if avail else None
    if avail < 2 or prev is None:
        return None
    path = np.vstack([prev, *(st.q_arm for st in steps)])  # from before to the final pose
    need = int(np.ceil(joint_arclength(path)[-1] / BLEND_STEP))
    m = min(avail, max(need - 1, 1))
    lo = k - m
    q_prev = samples[lo - 1].q.copy()
    q_prev[arm.q_index] = steps_at[lo - 1][-1].q_arm
    # the slider leaves from where it is at lo - 1 (not where it was before the window)
    path[0] = q_prev[arm.q_index]
    free = plan.free_arm
    out: list[AssistantSample] = []
    cable_prev = steps_at[lo - 1][-1].cable
    rows = along_joint_path(path, np.arange(1, m + 1) / (m + 1))
    for j, q_arm in enumerate(rows):
        i = lo + j
        s = samples[i]
        q = s.q.copy()
        q[arm.q_index] = q_arm
        if abs(kin.tcp_pose(q, g.arm)[2, 0]) < UPRIGHT:
            return None
        s_pt = checks.slider_point(q, g)
        touching = frozenset({free}) if held[i] and free else frozenset()
        c = checks.check(s_pt, s, g, q_prev, q_arm=q_arm, touching=touching, margin=False)
        if not c.ok or checks.sweep_collides(q_prev, c.q, arm,
                                             checks.scene(s, g, c.cable, touching)):
            return None
        if checks.cable_jump(cable_prev, c.cable):  # a motor command would be needed mid-step
            return None
        cable_prev = c.cable
        out.append(AssistantSample(i, False, q_arm, s_pt, c.cable, -1,
                                   checks.clearance_of(c, s, g, touching)))
        q_prev = c.q
    final = steps[-1]
    q_to = samples[k].q.copy()
    q_to[arm.q_index] = final.q_arm
    if checks.sweep_collides(q_prev, q_to, arm, checks.scene(samples[k], g, final.cable)) or \
            checks.cable_jump(cable_prev, final.cable):
        return None
    return out
