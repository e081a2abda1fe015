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
the slider was).

Then, between two samples where the timed plan stops anyway (the first and last
samples of the master's segments, the stays above), the slider arm keeps pace
with the master on its own path: the same joint path, but its share of the way at
each sample the master's share (Alg. 1's steps and spread transitions move the
slider fast where the master moves slowly and back, and a timed move then goes at
the slower of the two everywhere). The re-paced samples pass the shortcut's
checks; where one fails, the stretches either side of it are re-paced on their own.

And the corners are rounded: where two shortcuts meet, the slider arm's joint
path turns sharply, and a timed move through a sharp turn must slow down there
(both robots with it). Between two samples where the timed plan stops anyway
(the first and last samples of the master's segments, the stays above), the path
is averaged with a Gaussian over the master's way (:data:`ROUNDING`, widest first),
reflected about both ends so that they stay where they are; the rounded samples
pass the same checks as a shortcut's, else a narrower Gaussian is tried, and where
one sample fails, the stretches before and after it are rounded on their own.
A short stretch rounded on its own bunches its samples towards its middle (the
Gaussian is wider than the stretch), and a timed move then slows down and speeds
up through it; so the rounded path is re-paced once more, as above (task iii,
seed 2: 20.7 -> 19.2 s with both robots).
Everything is deterministic: no IK, no random numbers.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from tamp_tether import deadline
from tamp_tether.cable.checks import CableChecks
from tamp_tether.cable.slider import AssistantPlan, AssistantSample, chain
from tamp_tether.geometry import joint_arclength
from tamp_tether.task.trajectory import Sample, joint_way, master_progress, shares

log = logging.getLogger(__name__)

#: The slider stays this upright on a shortcut (cosine of the tilt of the hand's x
#: axis from the vertical), as on a spread transition.
UPRIGHT = 0.999
#: A stretch of the path whose joint length is within this share of its chord is
#: straight already and left as it is.
STRAIGHT_ENOUGH = 1.02
#: Shortcuts fully checked from one anchor before the path is left as it is there.
FULL_TRIES = 6
#: Widths of the Gaussian that rounds the slider arm's corners, tried in turn, in the
#: master's way (its joint change over the velocity limit, roughly seconds).
ROUNDING = (0.08, 0.04, 0.02)
#: Re-pacings (or roundings) checked between two stops before the rest of that
#: stretch is left as it is.
RESHAPE_TRIES = 12
#: A re-pacing or rounding that moves no joint by more than this is not worth
#: checking [rad].
RESHAPE_MIN = 1e-3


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
    # the master stops at its segments' ends: a corner there costs nothing
    seg = [(s.action, s.segment) for s in samples]
    ends = [k in (0, n - 1) or seg[k] != seg[k + 1] or seg[k] != seg[k - 1]
            for k in range(n)]
    i = 0
    while i < n - 1:
        deadline.check(f"the slider's corners at sample {i}")
        end = i + 1
        while not (anchor[end] or ends[end]):
            end += 1
        if end - i >= 3:
            sm.repace(i, end)
            sm.round(i, end)
            # where the rounding failed, the stretches either side were rounded on
            # their own, each by a Gaussian wider than itself: their samples bunch
            # towards their middles. The whole stretch is paced as the master again.
            sm.repace(i, end)
        i = end
    out = tuple(st for k in range(n) for st in sm.steps_at[k])
    log.info("slider smoothing: %d shortcuts over %d samples, %d stretches re-paced and %d "
             "rounded (%d samples), %d full checks, %d geometric", sm.taken, sm.changed,
             sm.repaced, sm.rounded, sm.reshaped_samples, sm.full_checks, sm.geometric_checks)
    return replace(plan, steps=out, min_clearance=min(st.clearance for st in out))


class _Shortcuts:
    """Shortcuts of the slider arm's path, tried and applied."""

    def __init__(self, checks: CableChecks, plan: AssistantPlan, samples, held, steps_at,
                 path: NDArray[np.float64]) -> None:
        self.checks, self.plan, self.samples, self.held = checks, plan, samples, held
        self.steps_at = steps_at
        self.path = path
        kin = checks.w.kin
        self.arm = chain(kin, plan.grasp)
        self.progress = master_progress(samples, np.asarray(kin.velocity_limits, dtype=float),
                                        [self.arm.q_index])
        #: work done: shortcuts taken, samples they changed, checks made
        self.taken = self.changed = self.full_checks = self.geometric_checks = 0
        self.rounded = self.repaced = self.reshaped_samples = 0
        self.vmax = np.asarray(kin.velocity_limits, dtype=float)[self.arm.q_index]

    def farthest(self, i: int, end: int) -> int:
        """Shortcut from anchor ``i`` to the farthest sample up to ``end`` it can reach;
        applies it; returns where it ends. The reach is searched with the cheap
        geometric tests (doubling, then halving the gap); the full checks then run once
        on that shortcut, and where a sample fails them, on the shortcut that ends at
        that sample instead (at most :data:`FULL_TRIES` times)."""
        good, bad, gap = i + 1, None, 2
        while True:
            j = min(i + gap, end)
            if not self._geometric(i, j):
                bad = j
                break
            good = j
            if j == end:
                break
            gap *= 2
        while bad is not None and bad - good > 1:
            j = (good + bad) // 2
            if self._geometric(i, j):
                good = j
            else:
                bad = j
        j = good
        for _ in range(FULL_TRIES):
            if j - i < 2:
                break
            steps, failed_at = self._full(i, j)
            if steps is not None:
                self._apply(steps)
                self.taken += bool(steps)
                self.changed += len(steps)
                return j
            j = failed_at if failed_at < j else j - 1
            while j - i >= 2 and not self._geometric(i, j):
                j -= 1
        return i + 1

    def _apply(self, steps: list[AssistantSample]) -> None:
        for st in steps:
            self.steps_at[st.sample] = [st]
            self.path[st.sample] = st.q_arm

    def round(self, i: int, j: int) -> None:
        """Round the path's corners between the stops i and j (see the module)."""
        self.rounded += self._improve(
            i, j, [lambda a, b, w=w: self._rounded(a, b, w) for w in ROUNDING])

    def repace(self, i: int, j: int) -> None:
        """Keep pace with the master between the stops i and j (see the module)."""
        self.repaced += self._improve(i, j, [self._repaced])

    def _improve(self, i: int, j: int, makers) -> int:
        """Replace the path between the stops i and j by the rows the first of
        ``makers`` (a, b -> rows of samples a+1 .. b-1) gives that pass the checks; where
        a sample fails, the stretches either side of it on their own, where the last
        sample fails, the next maker. Returns the stretches replaced."""
        todo = [(i, j, 0)]
        tries = done = 0
        while todo and tries < RESHAPE_TRIES:
            a, b, w = todo.pop()
            if b - a < 3 or w >= len(makers):
                continue
            rows = makers[w](a, b)
            if rows is None or np.max(np.abs(rows - self.path[a + 1:b])) <= RESHAPE_MIN:
                continue
            tries += 1
            steps, failed_at = self._checked(a, b, rows)
            log.debug("samples %d-%d, way %d of %d: %s", a, b, w + 1, len(makers),
                      "passes" if steps is not None else f"fails at sample {failed_at}")
            if steps is not None:
                self._apply(steps)
                done += 1
                self.reshaped_samples += len(steps)
            elif a < failed_at < b:  # either side of it on their own
                todo += [(failed_at, b, w), (a, failed_at, w)]
            else:
                todo.append((a, b, w + 1))
        return done

    def _repaced(self, i: int, j: int) -> NDArray[np.float64] | None:
        """The slider arm at samples i+1 .. j-1 on its own path from i to j, but with its
        share of the way (its largest joint change over the velocity limit, summed) at
        each sample the master's share of its way: neither waits for the other."""
        q = self.path[i:j + 1]
        own = joint_way(q, self.vmax)
        if own[-1] < 1e-9:
            return None
        at = shares(self.progress, i, j)[1:-1] * own[-1]
        return np.column_stack([np.interp(at, own, q[:, d]) for d in range(q.shape[1])])

    def _rounded(self, i: int, j: int, width: float) -> NDArray[np.float64]:
        """The path at samples i+1 .. j-1 averaged with a Gaussian of ``width`` over the
        master's way, the path reflected about both ends (point reflection: they stay
        where they are, straight stretches stay straight)."""
        u = self.progress[i:j + 1]
        q = self.path[i:j + 1]
        U = np.concatenate([u, 2 * u[0] - u[1:], 2 * u[-1] - u[:-1]])
        Q = np.vstack([q, 2 * q[0] - q[1:], 2 * q[-1] - q[:-1]])
        W = np.exp(-0.5 * ((U[None, :] - u[1:-1, None]) / width) ** 2)
        return (W @ Q) / W.sum(axis=1)[:, None]

    def _straight(self, i: int, j: int) -> bool:
        """The path from i to j is straight already."""
        seg = self.path[i:j + 1]
        chord = float(np.max(np.abs(seg[-1] - seg[0])))
        return bool(joint_arclength(seg)[-1] <= STRAIGHT_ENOUGH * chord + 1e-9)

    def _rows(self, i: int, j: int) -> NDArray[np.float64]:
        """The slider arm at samples i+1 .. j-1 on the straight joint line from i to j,
        its share of the line at each the master's share of the way."""
        a, b = self.path[i], self.path[j]
        u = shares(self.progress, i, j)
        return a + u[1:-1, None] * (b - a)

    def _geometric(self, i: int, j: int) -> bool:
        """The shortcut from i to j keeps the slider upright, its height, the
        tool-slider distance and the bends at every sample in between (no collision
        checks)."""
        if self._straight(i, j):
            return True
        checks, g, samples = self.checks, self.plan.grasp, self.samples
        kin = checks.w.kin
        for k, q_arm in zip(range(i + 1, j), self._rows(i, j), strict=True):
            q = samples[k].q.copy()
            q[self.arm.q_index] = q_arm
            self.geometric_checks += 1
            if abs(kin.tcp_pose(q, g.arm)[2, 0]) < UPRIGHT:
                return False
            if not checks.check(checks.slider_point(q, g), samples[k], g, q, coarse=True).ok:
                return False
        return True

    def _full(self, i: int, j: int) -> tuple[list[AssistantSample] | None, int]:
        """The slider steps for samples i+1 .. j-1 on the shortcut from i to j, every one
        checked as a reused pose with the sweep from the step before ([] when the path
        is straight already), or None and the first sample that fails."""
        if self._straight(i, j):
            return [], j
        return self._checked(i, j, self._rows(i, j))

    def _checked(self, i: int, j: int, rows: NDArray[np.float64]
                 ) -> tuple[list[AssistantSample] | None, int]:
        """The slider steps for samples i+1 .. j-1 with the slider arm at ``rows``, every
        one checked as a reused pose (upright, with the sweep from the step before), or
        None and the first sample that fails."""
        checks, g, samples = self.checks, self.plan.grasp, self.samples
        kin = checks.w.kin
        free = self.plan.free_arm
        q_prev = checks.q_from(self.steps_at[i][-1], samples[i], g)
        cable_prev = self.steps_at[i][-1].cable
        out = []
        for k, q_arm in zip(range(i + 1, j), rows, strict=True):
            s = samples[k]
            touching = frozenset({free}) if self.held[k] and free else frozenset()
            q = s.q.copy()
            q[self.arm.q_index] = q_arm
            if abs(kin.tcp_pose(q, g.arm)[2, 0]) < UPRIGHT:
                return None, k
            s_pt = checks.slider_point(q, g)
            self.full_checks += 1
            c = checks.check(s_pt, s, g, q_prev, q_arm=q_arm, touching=touching, margin=False)
            if not c.ok or checks.cable_jump(cable_prev, c.cable) or checks.sweep_collides(
                    q_prev, c.q, self.arm, checks.scene(s, g, c.cable, touching)):
                return None, k
            out.append(AssistantSample(k, False, q_arm, s_pt, c.cable, -1,
                                       checks.clearance_of(c, s, g, touching)))
            q_prev, cable_prev = c.q, c.cable
        last = self.steps_at[j][-1]
        q_to = checks.q_from(last, samples[j], g)
        touching = frozenset({free}) if self.held[j] and free else frozenset()
        if checks.cable_jump(cable_prev, last.cable) or checks.sweep_collides(
                q_prev, q_to, self.arm, checks.scene(samples[j], g, last.cable, touching)):
            return None, j
        return out, j
