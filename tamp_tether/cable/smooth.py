"""A smooth path for the slider arm.

Alg. 1 chooses the slider's pose sample by sample: a candidate about the tool
where the last one no longer passes, a kept pose where it still does, each with
its own IK solution. The slider arm's joint path through these poses zig-zags
(the candidate changes, the IK turns the hand about the vertical one way and
then back), and the timed plan, where both robots move through the samples
together, goes at the pace of that zig-zag: the master waits for the slider arm.

Here the path is shortcut: from a sample whose slider step stays (an anchor),
the slider arm goes on a straight joint line to the farthest later sample for
which every sample in between passes, with the arm on that line, what Alg. 1
asks of a reused pose (slider height, tool-slider distance omega +- tolerance,
bends, the gadget's shape check, collisions of everything incl. both cable
segments, the cable margin), the slider held upright (:data:`UPRIGHT`), the arm's
sweep from the previous step and, with a gadget that winds on command, no cable
length jump (:meth:`CableChecks.cable_jump`). Along the line the slider arm keeps
pace with the master: its share of the line at a sample is the master's share of
the way (the largest joint change relative to its velocity limit, summed) from
the anchor to that sample, so that neither arm waits for the other.

Samples whose slider step stays are the first and the last, the samples of a
tension hold and the one before it (the free hand holds the cable there), and
the samples of a transition and the one before it (a transition starts where
the slider was). Everything is deterministic: no IK, no random numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from tamp_tether import deadline
from tamp_tether.cable.checks import CableChecks
from tamp_tether.cable.slider import AssistantPlan, AssistantSample
from tamp_tether.geometry import joint_arclength
from tamp_tether.task.trajectory import Sample

#: The slider stays this upright on a shortcut (cosine of the tilt of the hand's x
#: axis from the vertical), as on a spread transition.
UPRIGHT = 0.999
#: A stretch of the path whose joint length is within this share of its chord is
#: straight already and left as it is.
STRAIGHT_ENOUGH = 1.02


def smooth_slider(checks: CableChecks, plan: AssistantPlan, samples: Sequence[Sample],
                  held: Sequence[bool]) -> AssistantPlan:
    """The plan with the slider arm's path between its anchors shortcut (``held``:
    per sample, the free hand holds the cable there)."""
    n = len(samples)
    if n < 3:
        return plan
    steps_at = plan.by_sample()
    trans = [any(st.transition for st in steps_at[k]) for k in range(n)]
    anchor = [k in (0, n - 1) or bool(held[k]) or bool(held[k + 1]) or trans[k] or trans[k + 1]
              for k in range(n)]
    path = np.array([steps_at[k][-1].q_arm for k in range(n)])
    sm = _Shortcuts(checks, plan, samples, held, steps_at, path)
    i = 0
    while i < n - 1:
        deadline.check(f"the slider's smoothing at sample {i}")
        end = i + 1
        while not anchor[end]:
            end += 1
        if end - i >= 2:
            j = sm.farthest(i, end)
            i = j
        else:
            i = end
    out = tuple(st for k in range(n) for st in sm.steps_at[k])
    return replace(plan, steps=out, min_clearance=min(st.clearance for st in out))


class _Shortcuts:
    """Shortcuts of the slider arm's path, tried and applied."""

    def __init__(self, checks: CableChecks, plan: AssistantPlan, samples, held, steps_at,
                 path: NDArray[np.float64]) -> None:
        self.checks, self.plan, self.samples, self.held = checks, plan, samples, held
        self.steps_at = steps_at
        self.path = path
        kin = checks.w.kin
        self.arm = kin.arms[plan.grasp.arm]
        Q = np.array([s.q for s in samples])
        vmax = np.asarray(kin.velocity_limits, dtype=float)
        master = np.ones(Q.shape[1], bool)
        master[self.arm.q_index] = False
        pace = np.max(np.abs(np.diff(Q[:, master], axis=0)) / vmax[master], axis=1)
        self.progress = np.concatenate([[0.0], np.cumsum(pace)])

    def farthest(self, i: int, end: int) -> int:
        """Shortcut from anchor ``i`` to the farthest sample up to ``end`` that it can
        reach (doubling, then halving the gap); applies it; returns where it ends."""
        good, good_steps, bad = i + 1, None, None
        gap = 2
        while True:
            j = min(i + gap, end)
            r = self._try(i, j)
            if r is None:
                bad = j
                break
            good, good_steps = j, r
            if j == end:
                break
            gap *= 2
        while bad is not None and bad - good > 1:
            j = (good + bad) // 2
            r = self._try(i, j)
            if r is None:
                bad = j
            else:
                good, good_steps = j, r
        for st in good_steps or ():
            self.steps_at[st.sample] = [st]
            self.path[st.sample] = st.q_arm
        return good

    def _try(self, i: int, j: int) -> list[AssistantSample] | None:
        """The slider steps for samples i+1 .. j-1 on the straight line from i to j
        ([] when the path there is straight already; None when one fails)."""
        seg = self.path[i:j + 1]
        chord = float(np.max(np.abs(seg[-1] - seg[0])))
        if joint_arclength(seg)[-1] <= STRAIGHT_ENOUGH * chord + 1e-9:
            return []
        p = self.progress[i:j + 1] - self.progress[i]
        u = p / p[-1] if p[-1] > 1e-12 else np.linspace(0.0, 1.0, j - i + 1)
        rows = seg[0] + u[1:-1, None] * (seg[-1] - seg[0])
        checks, g, samples = self.checks, self.plan.grasp, self.samples
        kin = checks.w.kin
        configs = []
        for k, q_arm in zip(range(i + 1, j), rows, strict=True):
            q = samples[k].q.copy()
            q[self.arm.q_index] = q_arm
            if abs(kin.tcp_pose(q, g.arm)[2, 0]) < UPRIGHT:
                return None
            s_pt = checks.slider_point(q, g)
            if not checks.check(s_pt, samples[k], g, q, coarse=True).ok:
                return None
            configs.append((k, q_arm, s_pt))
        free = self.plan.free_arm
        q_prev = checks.q_from(self.steps_at[i][-1], samples[i], g)
        cable_prev = self.steps_at[i][-1].cable
        out = []
        for k, q_arm, s_pt in configs:
            s = samples[k]
            touching = frozenset({free}) if self.held[k] and free else frozenset()
            c = checks.check(s_pt, s, g, q_prev, q_arm=q_arm, touching=touching, margin=False)
            if not c.ok or checks.cable_jump(cable_prev, c.cable) or checks.sweep_collides(
                    q_prev, c.q, self.arm, checks.scene(s, g, c.cable, touching)):
                return None
            out.append(AssistantSample(k, False, q_arm, s_pt, c.cable, -1,
                                       checks.clearance_of(c, s, g, touching)))
            q_prev, cable_prev = c.q, c.cable
        last = self.steps_at[j][-1]
        q_to = checks.q_from(last, samples[j], g)
        touching = frozenset({free}) if self.held[j] and free else frozenset()
        if checks.cable_jump(cable_prev, last.cable) or checks.sweep_collides(
                q_prev, q_to, self.arm, checks.scene(samples[j], g, last.cable, touching)):
            return None
        return out
