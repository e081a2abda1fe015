"""Tension hold: the assistant's free hand holds the cable while the master has let
go of the tool (for gadgets that pull an unheld tool, e.g. the balancer).

A hold window runs from the master opening its hand (a Release or a Regrasp)
until it holds the tool again (the end of the next Pick or of that Regrasp),
or to the end of the plan. Before the window the free hand moves (OMPL) to a
pre-hold pose beside the slider -> source segment and closes on it
(`CableHold`); after it, the hand opens, backs off and goes home
(`CableRelease`). During the window the slider stays where it is.

A grab after another hold takes, at each hold point, of its two grips (the jaw
either way along the cable, the wrist half a turn apart) the one nearer to the
last grip first, its IK started there: the hand may go straight on between the
two holds (:mod:`tamp_tether.cable.lockstep`), and a wrist that turns half a turn
in between slows the master down for as long (task iii seed 0: 2.1 s).
"""

from __future__ import annotations

import hashlib
import itertools
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tamp_tether import deadline
from tamp_tether.cable.checks import CableChecks
from tamp_tether.cable.slider import AssistantPlan, SliderGrasp, chain
from tamp_tether.errors import PlanningFailed
from tamp_tether.geometry import Mat4
from tamp_tether.motion.cartesian import CartesianFailed, cartesian_line
from tamp_tether.motion.rrt import MotionFailed, MotionOptions, plan_free_move
from tamp_tether.task.actions import (
    Action,
    CableHold,
    CableRelease,
    Pick,
    Regrasp,
    Release,
    Segment,
)
from tamp_tether.task.trajectory import Sample, joint_way
from tamp_tether.world.ik import AxisTarget, IKOptions, PoseTarget

#: Where on the slider -> source segment the hand grabs (fraction of its length).
HOLD_FRACTIONS = (0.3, 0.45, 0.6, 0.75, 0.9, 0.2, 0.1)
PRE_HOLD = 0.06  # back-off along the approach [m]
#: Least distance the free hand's arm keeps from the cable in its free moves to and from
#: the cable [m], whatever the scenario's cable margin (``planner.clearance.cable``, the
#: distance it keeps when larger): the timed move rounds the corners of the checked
#: path (mid_spot task ii once grazed the slider -> source segment by a hand's move home).
FREE_CABLE_MARGIN = 0.005
_X = np.array([1.0, 0.0, 0.0])


class HoldFailed(PlanningFailed):
    """A tension hold (or its let-go) cannot be planned; ``action`` is the index of
    the master action where it was needed."""

    def __init__(self, message: str, action: int, grab: bool = False) -> None:
        super().__init__(message)
        self.action = action
        #: the free hand cannot grab the cable before the window starting at ``action``
        self.grab = grab


@dataclass(frozen=True)
class HoldWindow:
    """Actions [first, last] during which the cable must be held."""

    first: int
    last: int


def hold_windows(actions: Sequence[Action]) -> list[HoldWindow]:
    """The windows in which no master hand holds the tool."""
    out = []
    i = 0
    while i < len(actions):
        if isinstance(actions[i], (Release, Regrasp)):
            j = i
            if isinstance(actions[i], Release):
                j = next((k for k in range(i + 1, len(actions)) if isinstance(actions[k], Pick)),
                         len(actions) - 1)
            out.append(HoldWindow(i, j))
            i = j + 1
        else:
            i += 1
    return out


def held_flags(samples: Sequence[Sample], windows: Sequence[HoldWindow]) -> list[bool]:
    inside = set()
    for w in windows:
        inside.update(range(w.first, w.last + 1))
    return [s.action in inside for s in samples]


@dataclass(frozen=True)
class HoldMotion:
    """The free hand's motions for one window (inserted before / after it).

    Attributes:
        window: The master actions during which the cable is held.
        hold, release: The free hand's grab and let-go (release None at the plan's end).
        point: Where the hand holds the cable [m].
        start, end: Master samples where the grab starts and the let-go happens.
        lead: Master samples along which the grab's first (free) segment runs,
            one per path row (empty: it runs while the master waits at ``start``).
        trail: The same for the let-go's last (free) segment, after ``end``.
        approach: Master samples along which the grab's approach (its last
            segment, onto the cable) runs, ending at ``start`` (empty: it runs while
            the others wait at ``start``); set only with ``lead``.
        depart: The same for the let-go's depart (its first segment, off the
            cable), from ``end``; set only with ``trail``.
    """

    window: HoldWindow
    hold: CableHold
    release: CableRelease | None
    point: NDArray[np.float64]
    start: int = 0
    end: int = 0
    lead: tuple[int, ...] = ()
    trail: tuple[int, ...] = ()
    approach: tuple[int, ...] = ()
    depart: tuple[int, ...] = ()


def plan_holds(checks: CableChecks, plan: AssistantPlan, samples: Sequence[Sample],
               actions: Sequence[Action], windows: Sequence[HoldWindow],
               motion: MotionOptions | None = None,
               known: HoldTest | None = None) -> list[HoldMotion]:
    """Plan the free hand's grab and let-go for every hold window (first with the
    grips ``known`` found while the AMS ran).

    Raises:
        HoldFailed: a window whose cable cannot be reached (says which action).
    """
    if not windows:
        return []
    w = checks.w
    kin = w.kin
    free = plan.free_arm
    if free is None:
        raise HoldFailed("tension hold needed but the slider's robot has no free hand",
                         windows[0].first)
    fa = kin.arms[free]
    vmax = np.asarray(kin.velocity_limits, dtype=float)[fa.q_index]
    by_sample = {s.sample: s for s in plan.steps if not s.transition}
    out = []
    for win in windows:
        before = [s for s in samples if s.action < win.first]
        start = before[-1] if before else samples[0]
        inside = [s for s in samples if win.first <= s.action <= win.last]
        step = by_sample[start.index]
        q = start.q.copy()
        q[chain(kin, plan.grasp).q_index] = step.q_arm
        q[fa.q_index] = w.home[fa.q_index]
        free_scene = checks.scene(start, plan.grasp, step.cable)
        touch_scene = checks.scene(start, plan.grasp, step.cable, frozenset({free}))
        why: Counter = Counter()
        hold = None
        cached = known.grip(start.index, plan.grasp, q, step.cable) if known else None
        # after a hold, the grips near the last one first (the hand may go straight on)
        near = np.asarray(out[-1].hold.segments[-1].path[-1], dtype=float) if out else None
        grips = hold_grips(checks, plan.grasp, free, start, q, step.cable, inside, why, near)
        first = [cached] if cached else []
        if near is not None:
            nearest = next(grips, None)
            if nearest is not None:
                first.append(nearest)
            first.sort(key=lambda g: _apart(g[0][fa.q_index], near, vmax))
        for _q_grip, T, q_pre in itertools.chain(first, grips):
            deadline.check(f"the free hand's grab before action {win.first}")
            try:
                go = plan_free_move(w, q, free, q_pre[fa.q_index], free_scene, motion,
                                    _clear_of_cable(checks, free_scene, free))
                q_go = q.copy()
                q_go[fa.q_index] = go[-1]
                approach = cartesian_line(w, q_go, free, T, touch_scene)
            except (MotionFailed, CartesianFailed) as exc:
                why[f"reaching the cable: {exc}"] += 1
                continue
            holding = start.holders
            hold = CableHold(free, segments=(Segment("free", free, go, holding),
                                             Segment("approach", free, approach, holding)))
            q_hold = q.copy()
            q_hold[fa.q_index] = approach[-1]
            break
        if hold is None:
            raise HoldFailed(f"tension hold before action {win.first} "
                                 f"({actions[win.first].describe()}): "
                                 + (", ".join(f"{k}: {v}" for k, v in why.most_common())
                                    or "no hold point"), win.first, grab=True)
        release = None
        if win.last < len(actions) - 1 or not isinstance(actions[win.last], Release):
            end = inside[-1]
            qe = end.q.copy()
            qe[chain(kin, plan.grasp).q_index] = step.q_arm
            qe[fa.q_index] = q_hold[fa.q_index]
            T_h = kin.tcp_pose(qe, free)
            T_back = T_h.copy()
            T_back[:3, 3] -= PRE_HOLD * T_h[:3, 2]
            end_scene = checks.scene(end, plan.grasp, step.cable, frozenset({free}))
            try:
                back = cartesian_line(w, qe, free, T_back, end_scene)
                qb = qe.copy()
                qb[fa.q_index] = back[-1]
                home_scene = checks.scene(end, plan.grasp, step.cable)
                home = plan_free_move(w, qb, free, w.home[fa.q_index], home_scene, motion,
                                      _clear_of_cable(checks, home_scene, free))
            except (MotionFailed, CartesianFailed) as exc:
                raise HoldFailed(f"letting go of the cable after action {win.last}: {exc}",
                                 win.last) from None
            holders = _holders_after(actions[win.last])
            release = CableRelease(free, segments=(Segment("depart", free, back, holders),
                                                   Segment("free", free, home, holders)))
        out.append(HoldMotion(win, hold, release, (T[:3, 3]).copy(), start.index,
                              inside[-1].index))
    return out


class HoldTest:
    """The AMS's hold_ok: from the slider pose at the last sample before a window,
    can the free hand grab the cable? The grip it finds is kept, and
    :func:`plan_holds` starts from it (the IK behind it is randomised).

    One test serves all the master's replans (:meth:`use` gives it each plan's
    samples and windows): its answers are kept under the content of the samples
    they looked at, so a resumed Alg. 1 run finds the grips of the part it reuses."""

    def __init__(self, checks: CableChecks) -> None:
        self.checks = checks
        self.samples: Sequence[Sample] = ()
        self.inside_after: dict[int, tuple[bytes, list[Sample]]] = {}
        self.grips: dict[tuple, tuple | None] = {}

    def use(self, samples: Sequence[Sample], windows: Sequence[HoldWindow]) -> HoldTest:
        """Answer for this plan's samples and hold windows from now on."""
        self.samples = samples
        self.inside_after = {}
        for win in windows:
            before = [s for s in samples if s.action < win.first]
            if before:
                inside = [s for s in samples if win.first <= s.action <= win.last]
                self.inside_after[before[-1].index] = (_content(before[-1], inside), inside)
        return self

    def key(self, index: int, grasp: SliderGrasp, q: NDArray[np.float64],
            cable: NDArray[np.float64]) -> tuple | None:
        """What the answer at the sample numbered ``index`` depends on (None: no window
        after it)."""
        entry = self.inside_after.get(index)
        if entry is None:
            return None
        q_slider = q[chain(self.checks.w.kin, grasp).q_index]
        return (entry[0], grasp.index, q_slider.tobytes(), np.asarray(cable).tobytes())

    def grip(self, index: int, grasp: SliderGrasp, q, cable) -> tuple | None:
        """The grip found for this slider pose before the window after the sample
        numbered ``index``."""
        key = self.key(index, grasp, q, cable)
        return None if key is None else self.grips.get(key)

    def __call__(self, k: int, grasp: SliderGrasp, q: NDArray[np.float64],
                 cable: NDArray[np.float64]) -> bool:
        start = self.samples[k]
        key = self.key(start.index, grasp, q, cable)
        if key is None:
            return True
        if key in self.grips:
            return self.grips[key] is not None
        inside = self.inside_after[start.index][1]
        checks = self.checks
        free = checks.free_arm(grasp)
        qf = q.copy()
        idx = checks.w.kin.arms[free].q_index
        qf[idx] = checks.w.home[idx]
        grip = next(hold_grips(checks, grasp, free, start, qf, cable, inside, Counter()), None)
        self.grips[key] = grip
        return grip is not None


def _content(start: Sample, inside: Sequence[Sample]) -> bytes:
    """A digest of the samples a hold test looks at."""
    m = hashlib.blake2b(digest_size=16)
    for s in (start, *inside):
        m.update(np.asarray(s.q, float).tobytes())
        m.update(np.asarray(s.T_world_tool, float).tobytes())
        m.update(f"{s.kind}|{sorted(s.holders)}".encode())
    return m.digest()


def hold_grips(checks: CableChecks, grasp: SliderGrasp, free: str, start: Sample,
               q: NDArray[np.float64], cable: NDArray[np.float64], inside: Sequence[Sample],
               why: Counter, near: NDArray[np.float64] | None = None
               ) -> Iterator[tuple[NDArray[np.float64], Mat4, NDArray[np.float64]]]:
    """Ways for the free hand to grab the slider -> source segment of ``cable``.

    The master is at ``start`` (the last sample before the window) and then moves
    through ``inside``; the slider hand stays where ``q`` has it. Yields (full
    configuration holding the cable, TCP pose there, pre-hold configuration), each
    collision-free at the start of the window and all through it; counts in ``why``
    what failed. ``near``: joints of the free arm (where the hand comes from) to start
    the IK from; at each hold point both grips (the jaw either way along the cable)
    are then tried and the one nearer to it in time at the velocity limits comes
    first, so that a wrist does not turn half a turn between two holds for a grip the
    other way round."""
    w, kin = checks.w, checks.w.kin
    fa = kin.arms[free]
    slider_idx = chain(kin, grasp).q_index
    top, source = cable[2], cable[-1]
    free_scene = checks.scene(start, grasp, cable)
    touch_scene = checks.scene(start, grasp, cable, frozenset({free}))
    seed = q
    if near is not None:
        seed = q.copy()
        seed[fa.q_index] = near
    vmax = np.asarray(kin.velocity_limits, dtype=float)[fa.q_index]

    def grip(target: AxisTarget) -> tuple | None:
        res = _collision_free_ik(w, seed, target, free, touch_scene, checks.rng, why)
        if res is None:
            return None
        if any(w.collision.in_collision(_with(s.q, res.q, fa.q_index, slider_idx,
                                              q[slider_idx]),
                                        checks.scene(s, grasp, cable, frozenset({free})))
               for s in inside):
            why["the master's motion hits the holding hand"] += 1
            return None
        T = kin.tcp_pose(res.q, free)
        T_pre = T.copy()
        T_pre[:3, 3] -= PRE_HOLD * T[:3, 2]
        pre = w.ik.solve(res.q, [PoseTarget(fa.tcp_frame, T_pre)], [free], IKOptions())
        if not pre.converged or w.collision.in_collision(pre.q, free_scene):
            why["no collision-free pre-hold pose"] += 1
            return None
        return res.q, T, pre.q

    for f in HOLD_FRACTIONS:
        p = top + f * (source - top)
        targets = _hold_targets(fa.tcp_frame, p, source - top)
        if near is None:
            yield from filter(None, map(grip, targets))
            continue
        found = [g for g in map(grip, targets) if g is not None]
        found.sort(key=lambda g: _apart(g[0][fa.q_index], near, vmax))
        yield from found


def _apart(a: NDArray[np.float64], b: NDArray[np.float64], vmax: NDArray[np.float64]) -> float:
    """How far apart two configurations of one arm are: the largest joint change over
    its velocity limit [s]."""
    return float(joint_way(np.array([a, b]), vmax)[-1])


def _holders_after(action: Action) -> frozenset[str]:
    """The master arms holding the tool once ``action`` (a window's last) is done."""
    if isinstance(action, Pick):
        return frozenset({action.arm})
    if isinstance(action, Regrasp):
        return frozenset({action.to_arm})
    return frozenset()


def _collision_free_ik(w, q, target, arm: str, scene, rng, why: Counter, tries: int = 8):
    """An IK solution of ``arm`` for ``target`` that is collision-free in ``scene``:
    from ``q``, then from random configurations of the arm. None (reasons counted
    in ``why``) when none of ``tries`` attempts gives one."""
    a = w.kin.arms[arm]
    for k in range(tries):
        q0 = q
        if k:
            q0 = q.copy()
            q0[a.q_index] = rng.uniform(a.lower, a.upper)
        res = w.ik.solve(q0, [target], [arm], IKOptions(), rng)
        if not res.converged:
            why["no IK for the free hand at the cable"] += 1
            continue
        if w.collision.in_collision(res.q, scene):
            c = w.collision.contacts(res.q, scene, arm)
            why[f"free hand at the cable: collision {c[0] if c else ''}".strip()] += 1
            continue
        return res
    return None


def _with(q_master, q_free_full, free_idx, slider_idx, q_slider):
    q = q_master.copy()
    q[free_idx] = q_free_full[free_idx]
    q[slider_idx] = q_slider
    return q


def _hold_targets(frame: str, p: NDArray[np.float64], cable_dir: NDArray[np.float64]
                  ) -> list[AxisTarget]:
    """IK targets grabbing the cable at p: the TCP x axis along the cable (so the
    approach and the jaw are across it), turned either way; the rotation about the
    cable is left to the IK."""
    c = cable_dir / np.linalg.norm(cable_dir)
    return [AxisTarget(frame, p, _X, c), AxisTarget(frame, p, _X, -c)]


def merge_holds(actions: Sequence[Action], holds: Sequence[HoldMotion]) -> list[Action]:
    """The action list with each CableHold before its window and CableRelease after it."""
    before = {h.window.first: h.hold for h in holds}
    after = {h.window.last: h.release for h in holds if h.release is not None}
    out: list[Action] = []
    for i, a in enumerate(actions):
        if i in before:
            out.append(before[i])
        out.append(a)
        if i in after:
            out.append(after[i])
    return out


def _clear_of_cable(checks: CableChecks, scene, arm: str):
    """Path constraint of a free move of ``arm``: the scenario's cable margin from the
    cable, at least :data:`FREE_CABLE_MARGIN`."""
    margin = max(checks.cable_margin, FREE_CABLE_MARGIN)
    return lambda q: not checks.arm_near_cable(q, scene, arm, margin)
