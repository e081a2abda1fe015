"""The free hand moves while the master does.

A tension hold's grab starts with a free move of the assistant's free hand from
its home to a pre-hold pose beside the cable, and its let-go ends with the move
back home. Planned on their own (:mod:`tamp_tether.cable.hold`) both run while
the master and the slider stand still. Here each of these two moves is tied,
where it is collision-free, to the master's samples around the window: the
grab's free move to the last samples before it (the hand arrives when the master
does), the let-go's move home to the first samples after it. The master, the
slider and the free hand then move together, and the plan is shorter by about
the duration of those moves. A move is tied to as many samples as the master
takes at least ``FREE_PACE`` times as long over as the hand's move would alone
(both at their velocity limits), the hand's share of its path at each sample the
master's share of its way, so that the hand does not slow the master down.

A tied move is checked over everything that moves meanwhile: the master's
samples, the slider's steps (the transitions too, during which the master and
the free hand wait) and the free hand along its path, every ``CHECK_STEP`` rad
of any joint, against robots, tool, slider, table and the cable as predicted at
each state; the free hand's arm keeps ``ROBOT_MARGIN`` from the robots and
``CABLE_MARGIN`` from the cable (it closes
on the cable only in the grab's approach, which is not tied). Where the check
fails the move is tied to fewer samples (halved, while the hand moves at most
``MAX_FREE_STEP`` per sample), else it stays a move on its own.

Between a let-go and the next grab the hand does not go home when it need not:
the let-go's move home and the grab's move out become one straight joint line
from where the hand lets go to where it grabs next, its first half tied after
the let-go and its second half before the grab (both checked as above); where
either half cannot be tied, the hand goes home as planned.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from tamp_tether.cable.checks import CableChecks
from tamp_tether.cable.hold import HoldMotion
from tamp_tether.cable.slider import AssistantPlan
from tamp_tether.geometry import along_joint_path, joint_arclength
from tamp_tether.task.trajectory import Sample, master_progress, shares
from tamp_tether.world.collision import Scene

#: A tied free move is spread over samples the master takes this many times as long
#: over as the free hand's move alone would take (both at their velocity limits), so
#: that the hand does not slow the master down.
FREE_PACE = 1.2
#: Resolution [rad] of the check of a tied move (largest joint change of any arm).
CHECK_STEP = 0.01
#: Largest joint step [rad] of the free hand per sample a move may be tied with
#: (fewer samples than that: the move stays on its own; big steps between samples
#: leave the timed move further from the checked straight lines).
MAX_FREE_STEP = 0.1
#: Distance the free hand keeps from the cable during a tied move [m].
CABLE_MARGIN = 0.01
#: Distance the free hand's arm keeps from every robot body off it during a tied
#: move [m]: the timed move passes between the checked states (a tied move of task
#: iv once grazed the slider arm by 0.14 mm there).
ROBOT_MARGIN = 0.005
#: Fewest samples a move is tied to.
MIN_SAMPLES = 3


def tie_free_moves(checks: CableChecks, plan: AssistantPlan, samples: Sequence[Sample],
                   holds: Sequence[HoldMotion]) -> list[HoldMotion]:
    """The holds with their free moves tied to the master's samples where that is
    collision-free (``lead`` / ``trail`` set, those segments' paths resampled)."""
    if not holds or plan.free_arm is None:
        return list(holds)
    tie = _Tie(checks, plan, samples)
    out: list[HoldMotion] = []
    lo = 0  # first sample at which the free hand is at home and may leave
    direct: tuple[tuple[int, ...], NDArray[np.float64]] | None = None  # the next lead
    for k, h in enumerate(holds):
        if direct is not None:  # coming straight from the last let-go, not from home
            (lead, go), direct = direct, None
        else:
            lead, go = tie.fit(h.hold.segments[0].path, range(lo, h.start + 1), "lead")
        hold = h.hold
        if lead:
            hold = replace(hold, segments=(replace(hold.segments[0], path=go),
                                           *hold.segments[1:]))
        release, trail = h.release, ()
        if release is not None:
            nxt = holds[k + 1] if k + 1 < len(holds) else None
            if nxt is not None:
                trail, back, direct = tie.straight_on(release.segments[-1].path,
                                                      nxt.hold.segments[0].path, h.end,
                                                      nxt.start)
            if not trail:
                hi = (h.end + max(0, (nxt.start - h.end) // 2) if nxt is not None
                      else len(samples) - 1)
                trail, back = tie.fit(release.segments[-1].path, range(h.end, hi + 1),
                                      "trail")
            if trail:
                release = replace(release, segments=(
                    *release.segments[:-1], replace(release.segments[-1], path=back)))
            lo = (trail[-1] if trail else h.end) + 1
        out.append(replace(h, hold=hold, release=release, lead=lead, trail=trail))
    return out


class _Tie:
    """The states of the master and the slider per sample, and the check of the
    free hand moving along them."""

    def __init__(self, checks: CableChecks, plan: AssistantPlan, samples: Sequence[Sample]) -> None:
        self.checks, self.plan, self.samples = checks, plan, samples
        kin = checks.w.kin
        self.free_idx = kin.arms[plan.free_arm].q_index
        self.slider_idx = kin.arms[plan.grasp.arm].q_index
        self.steps = plan.by_sample()
        vmax = np.asarray(kin.velocity_limits, dtype=float)
        self.vmax_free = vmax[self.free_idx]
        self.progress = master_progress(samples, vmax, [self.free_idx, self.slider_idx])

    def fit(self, path: NDArray[np.float64], window: range, where: str
            ) -> tuple[tuple[int, ...], NDArray[np.float64]]:
        """The samples (from the window's end for a lead, its start for a trail) a
        path is tied to, and the path resampled to one row per sample; () when it
        cannot be tied. As many samples as the master needs to take at least as long as
        the free hand's move (each arm's largest joint change over its velocity limit),
        the hand's share of its path at each sample the master's share of its way;
        where that does not pass, half as many."""
        length = float(joint_arclength(path)[-1])
        own = float(np.sum(np.max(np.abs(np.diff(path, axis=0)) / self.vmax_free, axis=1))) \
            if len(path) > 1 else 0.0
        m = min(len(window), self._samples_for(own * FREE_PACE, window, where))
        fewest = max(MIN_SAMPLES, math.ceil(length / MAX_FREE_STEP) + 1)
        while m >= fewest:
            idx = tuple(window[-m:]) if where == "lead" else tuple(window[:m])
            rows = self._paced(path, idx)
            if self._free(idx, rows):
                return idx, rows
            m //= 2
        return (), path

    def straight_on(self, home: NDArray[np.float64], out: NDArray[np.float64], end: int,
                    start: int) -> tuple[tuple[int, ...], NDArray[np.float64], tuple | None]:
        """A let-go's move home (``home``, after sample ``end``) and the next grab's move
        out (``out``, up to sample ``start``) as one straight joint line from where the
        let-go leaves the hand to where the grab wants it, without going home: its
        first half tied as the let-go's trail, its second half as the grab's lead, each
        as :meth:`fit` ties a move, the hand checked where it waits between them.
        Returns the trail and its rows, and (lead, rows) for
        the grab; ((), home, None) where either half cannot be tied."""
        a, b = np.asarray(home[0], dtype=float), np.asarray(out[-1], dtype=float)
        mid = (a + b) / 2
        if start - end < 2 * MIN_SAMPLES:
            return (), home, None
        half = end + (start - end) // 2
        trail, back = self.fit(np.array([a, mid]), range(end, half + 1), "trail")
        if not trail:
            return (), home, None
        lead, go = self.fit(np.array([mid, b]), range(trail[-1] + 1, start + 1), "lead")
        if not lead:
            return (), home, None
        # between the two the hand waits half-way, not at home: checked there too
        wait = tuple(range(trail[-1] + 1, lead[0]))
        if wait and not self._free(wait, np.repeat(mid[None, :], len(wait), axis=0)):
            return (), home, None
        return trail, back, (lead, go)

    def _samples_for(self, duration: float, window: range, where: str) -> int:
        """The fewest samples at the window's end (lead) or start (trail) over which the
        master takes about ``duration`` [s] (all of them when it takes less)."""
        p = self.progress
        if where == "lead":
            end = window[-1]
            for m in range(2, len(window) + 1):
                if p[end] - p[end - m + 1] >= duration:
                    return m
        else:
            start = window[0]
            for m in range(2, len(window) + 1):
                if p[start + m - 1] - p[start] >= duration:
                    return m
        return len(window)

    def _paced(self, path: NDArray[np.float64], idx: Sequence[int]) -> NDArray[np.float64]:
        """The path at one row per sample of ``idx``, its share at each the master's
        share of its way over them (evenly where the master stands still, or where that
        would move the hand more than ``MAX_FREE_STEP`` between two samples)."""
        rows = along_joint_path(path, shares(self.progress, idx[0], idx[-1]))
        if np.max(np.abs(np.diff(rows, axis=0))) <= MAX_FREE_STEP:
            return rows
        return along_joint_path(path, np.linspace(0.0, 1.0, len(idx)))

    def _states(self, idx: Sequence[int], rows: NDArray[np.float64]):
        """(configuration, scene) of everything, in the order it happens over the
        samples ``idx`` with the free hand at ``rows``."""
        prev = self._slider_before(idx[0])
        for i, row in zip(idx, rows, strict=True):
            s = self.samples[i]
            steps = self.steps[i]
            trans = [st for st in steps if st.transition]
            q = s.q.copy()
            q[self.free_idx] = row
            # a transition: the master arrives with the slider where it was, then waits
            q[self.slider_idx] = prev if trans else steps[-1].q_arm
            yield q.copy(), self._scene(s, q)
            if trans:
                for st in [*trans, steps[-1]]:
                    q[self.slider_idx] = st.q_arm
                    yield q.copy(), self._scene(s, q)
            prev = steps[-1].q_arm

    def _slider_before(self, i: int) -> NDArray[np.float64]:
        steps = self.steps[i - 1] if i > 0 else self.steps[0]
        return steps[-1].q_arm

    def _scene(self, s: Sample, q: NDArray[np.float64]) -> Scene:
        checks = self.checks
        slider = checks.slider_point(q, self.plan.grasp)
        pts = checks.cable_shape(checks.attach(s)[0], slider, checks.source(q)).points
        return replace(checks.scene(s, self.plan.grasp, pts),
                       margin_arms=frozenset({self.plan.free_arm}), margin=ROBOT_MARGIN)

    def _free(self, idx: Sequence[int], rows: NDArray[np.float64]) -> bool:
        coll = self.checks.w.collision
        prev = None
        for q, scene in self._states(idx, rows):
            qs = [q]
            if prev is not None:
                n = math.ceil(float(np.max(np.abs(q - prev))) / CHECK_STEP)
                qs = [prev + (q - prev) * (k / n) for k in range(1, n + 1)] if n else []
            for qk in qs:
                if coll.in_collision(qk, scene) or self.checks.arm_near_cable(
                        qk, scene, self.plan.free_arm, CABLE_MARGIN):
                    return False
            prev = q
        return True
