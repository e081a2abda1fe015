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
``CABLE_MARGIN`` from the cable (it closes on the cable only in the grab's
approach, tied as below). Where the check
fails the move is tied to fewer samples (halved, while the hand moves at most
``MAX_FREE_STEP`` per sample), else it stays a move on its own.

The grab's approach onto the cable (the short line from the pre-hold pose to the
grip) and the let-go's depart off it are tied the same way, to the last samples
before the grab and the first after the let-go: the hand then holds the cable
when the master arrives and lets go of it as the master leaves. The arm keeps
``CABLE_MARGIN`` from the tool -> slider segment, its hand does not touch the
slider -> source segment but at the grip, over the last step into the grip (the
first out of it) not where the segment, which moves with the slider, was at
either end of the step, and the segment stays within ``GRAB_DRIFT`` of the grip.
An approach is tied only with the free move before it, a depart only with the
move after it; where that move cannot be tied after a depart over as many samples
as it asks for, the depart is tried over half as many (the move after it then has
more of the master's samples before the next grab), down to not tied at all.

Between a let-go and the next grab the hand does not go home when it need not:
the let-go's move home and the grab's move out become one straight joint line
from where the hand lets go to where it grabs next, its first half tied after
the let-go and its second half before the grab (both checked as above); where
either half cannot be tied, the hand goes home as planned.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from tamp_tether.cable.checks import CableChecks
from tamp_tether.cable.hold import HoldMotion
from tamp_tether.cable.slider import AssistantPlan, chain
from tamp_tether.geometry import along_joint_path, joint_arclength, point_segment_distance
from tamp_tether.task.actions import CableRelease
from tamp_tether.task.trajectory import Sample, joint_way, master_progress, shares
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
#: How far [m] the cable's slider -> source segment may move from the free hand's
#: grip over the last step of a tied approach (the first of a tied depart), while
#: the hand closes on it (opens from it) with the slider moving along with the
#: master (the hand touches it at neither end of that step). 1 cm let task iii seed 1
#: tie a grab whose segment moved 5.6 mm, and slowed that plan by more than it saved.
GRAB_DRIFT = 0.005
#: Fewest samples a move is tied to.
MIN_SAMPLES = 3


def tie_free_moves(checks: CableChecks, plan: AssistantPlan, samples: Sequence[Sample],
                   holds: Sequence[HoldMotion]) -> list[HoldMotion]:
    """The holds with their moves tied to the master's samples where that is
    collision-free (``lead``, ``approach``, ``depart``, ``trail`` set, those
    segments' paths resampled to one row per sample)."""
    if not holds or plan.free_arm is None:
        return list(holds)
    tie = _Tie(checks, plan, samples)
    n = len(holds)
    # the samples between two holds are split half-way: the let-go's moves in the
    # first half, the next grab's in the second
    mids = [holds[k].end + max(0, holds[k + 1].start - holds[k].end) // 2
            for k in range(n - 1)]
    grabs = [tie.onto(h.hold.segments[-1].path, h.start, mids[k - 1] + 1 if k else 0)
             if len(h.hold.segments) > 1 else ((), h.hold.segments[-1].path)
             for k, h in enumerate(holds)]
    out: list[HoldMotion] = []
    lo = 0  # first sample at which the free hand is at home and may leave
    direct: tuple[tuple[int, ...], NDArray[np.float64]] | None = None  # the next lead
    for k, h in enumerate(holds):
        onto, onto_rows = grabs[k]
        if direct is not None:  # coming straight from the last let-go, not from home
            (lead, go), direct = direct, None
        else:
            lead, go = tie.fit(h.hold.segments[0].path,
                               range(lo, (onto[0] if onto else h.start) + 1), "lead",
                               eased=(True, bool(onto)))
            if onto and not lead:  # no free move tied before the approach: untie it too
                onto = ()
                lead, go = tie.fit(h.hold.segments[0].path, range(lo, h.start + 1), "lead")
        hold = h.hold
        if lead:
            segs = list(hold.segments)
            segs[0] = replace(segs[0], path=go)
            if onto:
                segs[-1] = replace(segs[-1], path=onto_rows)
            hold = replace(hold, segments=tuple(segs))
        else:
            onto = ()
        release, trail, off = h.release, (), ()
        if release is not None:
            nxt = holds[k + 1] if k + 1 < n else None
            ceiling = mids[k] if nxt is not None else len(samples) - 1
            nxt_start = (grabs[k + 1][0][0] if grabs[k + 1][0] else nxt.start) \
                if nxt is not None else 0
            for depart, rows in _departs(tie, release, h.end, ceiling):
                after = depart[-1] if depart else h.end
                if nxt is not None:
                    trail, back, direct = tie.straight_on(
                        release.segments[-1].path, nxt.hold.segments[0].path, after,
                        nxt_start, (bool(depart), bool(grabs[k + 1][0])))
                if not trail:
                    hi = (after + max(0, (nxt_start - after) // 2) if nxt is not None
                          else len(samples) - 1)
                    trail, back = tie.fit(release.segments[-1].path, range(after, hi + 1),
                                          "trail", eased=(bool(depart), True))
                if trail:
                    off, off_rows = depart, rows
                    break
            if trail:
                segs = list(release.segments)
                segs[-1] = replace(segs[-1], path=back)
                if off:
                    segs[0] = replace(segs[0], path=off_rows)
                release = replace(release, segments=tuple(segs))
            lo = (trail[-1] if trail else h.end) + 1
        out.append(replace(h, hold=hold, release=release, lead=lead, trail=trail,
                           approach=onto, depart=off))
    return out


def _departs(tie: _Tie, release: CableRelease, end: int, ceiling: int
             ) -> Iterator[tuple[tuple[int, ...], NDArray[np.float64]]]:
    """A let-go's depart off the cable tied to the first samples from ``end`` (up to
    ``ceiling``), then tied to half as many samples each time (leaving the move home
    after it more of the master's samples), then not tied: the caller takes the
    first after which the move home ties too."""
    path = release.segments[0].path
    if len(release.segments) > 1:
        while ceiling > end:
            off, rows = tie.off(path, end, ceiling)
            if not off:
                break
            yield off, rows
            ceiling = end + len(off) // 2 - 1
    yield (), path


class _Tie:
    """The states of the master and the slider per sample, and the check of the
    free hand moving along them."""

    def __init__(self, checks: CableChecks, plan: AssistantPlan, samples: Sequence[Sample]) -> None:
        self.checks, self.plan, self.samples = checks, plan, samples
        kin = checks.w.kin
        self.free_idx = kin.arms[plan.free_arm].q_index
        self.slider_idx = chain(kin, plan.grasp).q_index
        self.steps = plan.by_sample()
        vmax = np.asarray(kin.velocity_limits, dtype=float)
        self.vmax_free = vmax[self.free_idx]
        self.progress = master_progress(samples, vmax, [self.free_idx, self.slider_idx])

    def fit(self, path: NDArray[np.float64], window: range, where: str,
            grab: str | None = None, eased: tuple[bool, bool] | None = None
            ) -> tuple[tuple[int, ...], NDArray[np.float64]]:
        """The samples (from the window's end for a lead, its start for a trail) a
        path is tied to, and the path resampled to one row per sample; () when it
        cannot be tied. As many samples as the master needs to take at least as long as
        the free hand's move (each arm's largest joint change over its velocity limit),
        the hand's share of its path at each sample the master's share of its way;
        where that does not pass, half as many. ``grab``: the move ends on the cable
        (``"onto"``, an approach) or starts there (``"off"``, a depart), see
        :meth:`_free`. ``eased``: whether the hand starts / ends its move while the
        master moves (default: a lead ends and a trail starts where the master stands
        still); there its share of the path grows from a standstill (:func:`_ease`),
        and the move gets as many more samples as that needs."""
        if eased is None:
            eased = (True, False) if where == "lead" else (False, True)
        length = float(joint_arclength(path)[-1])
        own = float(joint_way(path, self.vmax_free)[-1])
        m = min(len(window), self._samples_for(own * FREE_PACE * _PEAK[eased], window,
                                               where))
        fewest = max(MIN_SAMPLES, math.ceil(length / MAX_FREE_STEP) + 1)
        while m >= fewest:
            idx = tuple(window[-m:]) if where == "lead" else tuple(window[:m])
            rows = self._paced(path, idx, eased)
            if self._free(idx, rows, grab):
                return idx, rows
            m //= 2
        return (), path

    def onto(self, path: NDArray[np.float64], start: int, floor: int
             ) -> tuple[tuple[int, ...], NDArray[np.float64]]:
        """A grab's approach onto the cable tied to the last samples up to ``start``
        (not before ``floor``), as :meth:`fit` ties a move (checked as
        :meth:`_free` says for ``grab="onto"``)."""
        if start <= floor or self._moving(start):
            return (), path
        return self.fit(path, range(floor, start + 1), "lead", grab="onto")

    def off(self, path: NDArray[np.float64], end: int, ceiling: int
            ) -> tuple[tuple[int, ...], NDArray[np.float64]]:
        """A let-go's depart off the cable tied to the first samples from ``end`` (up
        to ``ceiling``)."""
        if ceiling <= end or self._moving(end):
            return (), path
        return self.fit(path, range(end, ceiling + 1), "trail", grab="off")

    def _moving(self, i: int) -> bool:
        """The slider makes a transition at sample i."""
        return any(st.transition for st in self.steps[i])

    def straight_on(self, home: NDArray[np.float64], out: NDArray[np.float64], end: int,
                    start: int, moving: tuple[bool, bool] = (False, False)
                    ) -> tuple[tuple[int, ...], NDArray[np.float64], tuple | None]:
        """A let-go's move home (``home``, after sample ``end``) and the next grab's move
        out (``out``, up to sample ``start``) as one straight joint line from where the
        let-go leaves the hand to where the grab wants it, without going home: its
        first half tied as the let-go's trail, its second half as the grab's lead, each
        as :meth:`fit` ties a move, the hand checked where it waits between them.
        ``moving``: whether the master moves at ``end`` (a depart tied before) and at
        ``start`` (an approach tied after). Returns the trail and its rows, and (lead,
        rows) for the grab; ((), home, None) where either half cannot be tied."""
        a, b = np.asarray(home[0], dtype=float), np.asarray(out[-1], dtype=float)
        mid = (a + b) / 2
        if start - end < 2 * MIN_SAMPLES:
            return (), home, None
        half = end + (start - end) // 2
        trail, back = self.fit(np.array([a, mid]), range(end, half + 1), "trail",
                               eased=(moving[0], True))
        if not trail:
            return (), home, None
        lead, go = self.fit(np.array([mid, b]), range(trail[-1] + 1, start + 1), "lead",
                            eased=(True, moving[1]))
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

    def _paced(self, path: NDArray[np.float64], idx: Sequence[int],
               eased: tuple[bool, bool]) -> NDArray[np.float64]:
        """The path at one row per sample of ``idx``, its share at each the master's
        share of its way over them (evenly where the master stands still, or where that
        would move the hand more than ``MAX_FREE_STEP`` between two samples), eased
        at the ends in ``eased``."""
        rows = along_joint_path(path, _ease(shares(self.progress, idx[0], idx[-1]), eased))
        if np.max(np.abs(np.diff(rows, axis=0))) <= MAX_FREE_STEP:
            return rows
        return along_joint_path(path, _ease(np.linspace(0.0, 1.0, len(idx)), eased))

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

    def _free(self, idx: Sequence[int], rows: NDArray[np.float64],
              grab: str | None = None) -> bool:
        """The free hand along ``rows`` at the samples ``idx`` is clear of everything,
        its arm ``CABLE_MARGIN`` from the cable.

        ``grab="onto"`` (an approach ending on the cable) / ``"off"`` (a depart
        starting there): the arm keeps the margin from the tool -> slider segment
        only; its hand must not touch the slider -> source segment (the one it closes
        on or opens from) but at the grip itself, and over the last step into the
        grip (the first out of it), where that segment moves with the slider, it must
        not touch it where it was at either end of the step, and the segment stays
        within ``GRAB_DRIFT`` of the grip."""
        coll = self.checks.w.collision
        free = self.plan.free_arm
        states = list(self._states(idx, rows))
        grip = {"onto": len(states) - 1, "off": 0}.get(grab or "", -1)
        step_in = {"onto": len(states) - 1, "off": 1}.get(grab or "", -1)
        prev = prev_scene = None
        for k, (q, scene) in enumerate(states):
            near = replace(scene, cable=scene.cable[:1]) if grab else scene
            scenes = [scene]
            if k == step_in and prev is not None:
                if not self._drift_ok(q if grab == "onto" else prev,
                                      prev_scene if grab == "onto" else scene):
                    return False
                scenes.append(prev_scene)
            qs = [q]
            if prev is not None:
                n = math.ceil(float(np.max(np.abs(q - prev))) / CHECK_STEP)
                qs = [prev + (q - prev) * (j / n) for j in range(1, n + 1)] if n else []
            for j, qk in enumerate(qs):
                at_grip = k == grip and j == len(qs) - 1
                on = [replace(scene, cable_touching=frozenset({free}))] if at_grip else scenes
                if any(coll.in_collision(qk, sc) for sc in on) or self.checks.arm_near_cable(
                        qk, near, free, CABLE_MARGIN):
                    return False
            prev, prev_scene = q, scene
        return True

    def _drift_ok(self, q_grip: NDArray[np.float64], scene: Scene) -> bool:
        """The free hand's TCP at ``q_grip`` (on the cable) is within ``GRAB_DRIFT``
        of the slider -> source segment of ``scene``."""
        p = self.checks.w.kin.tcp_pose(q_grip, self.plan.free_arm)[:3, 3]
        a, b = (np.asarray(v, dtype=float) for v in scene.cable[-1])
        return point_segment_distance(p, a, b) <= GRAB_DRIFT


#: The steepest slope of :func:`_ease` for (start eased, end eased): the hand's
#: fastest share of its path per share of the master's.
_PEAK = {(False, False): 1.0, (True, False): 4.0 / 3.0, (False, True): 4.0 / 3.0,
         (True, True): 1.5}


def _ease(s: NDArray[np.float64], eased: tuple[bool, bool]) -> NDArray[np.float64]:
    """The shares ``s`` (0 .. 1) remapped so that the hand's share grows from a
    standstill at the eased ends: the hand does not start or stop at full speed
    while the master moves (a jump in its velocity the timed move would have to
    slow everything down for)."""
    s = np.asarray(s, dtype=float)
    if eased == (True, True):
        return s * s * (3.0 - 2.0 * s)
    if eased == (True, False):
        return s * s * (2.0 - s)
    if eased == (False, True):
        r = 1.0 - s
        return 1.0 - r * r * (2.0 - r)
    return s
