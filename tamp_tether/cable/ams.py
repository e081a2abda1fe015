"""The assistant motion sequence (AMS): the paper's Algorithm 1.

For every sample l of the master's plan (tool attach point t, attach frame
rotation R), the slider candidates are ``s_i = t + omega R d_i`` for the 13
directions d_i of the scenario (theta = 0 first). They are tried in the order
i_last, i_last + 1, i_last - 1, i_last + 2, ... (:func:`nexti`) and the first
that passes :meth:`AMSPlanner.check` is taken: assistant IK for the
slider-holding hand with the current slider grasp, both cable segments
collision-free against both robots, the tool, the table and the obstacles,
bend at the tool and at the slider within the limit, tool-slider distance
within omega +- tolerance, and the assistant free of collision. When no
candidate passes, the previous assistant pose is kept if it still passes
(isReusable); otherwise the whole sequence restarts with the next slider grasp
(reasonGrasp). Between two chosen slider positions more than ``step`` apart the
slider moves on a straight line in IK steps, each checked the same way.

The slider is held upright: the cable enters at its bottom ``s`` and leaves at
its top ``s + b z``. It is symmetric about the vertical, so a slider grasp is
(arm, which way the hand is turned): the TCP sits at the slider centre with its
x axis vertical (up or down), approach and jaw horizontal, so the fingers stay
clear of the vertical cable; the rotation about the vertical is left to the IK,
which keeps it close to the previous step.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tamp_tether.cable.ends import (
    MARGIN_EXIT,
    TRIM_SLIDER,
    TRIM_SOURCE,
    TRIM_TOOL,
    WINDING_SLACK,
)
from tamp_tether.cable.slider import (
    AMSOptions,
    AssistantPlan,
    AssistantSample,
    SliderGrasp,
    hold_directions,
    nexti,
    slider_grasps,
)
from tamp_tether.errors import PlanningFailed
from tamp_tether.gadgets.api import CableShape, Gadget
from tamp_tether.geometry import Mat4, angle_between, inv, trim_segment
from tamp_tether.task.trajectory import Sample
from tamp_tether.world.collision import Attached, Scene
from tamp_tether.world.ik import AxisTarget, IKOptions
from tamp_tether.world.world import World

log = logging.getLogger(__name__)


class AssistantFailed(PlanningFailed):
    """No slider motion keeps the cable clear. Attributes: sample and action (indices
    into the master's plan) where the best slider grasp got stuck; why."""

    def __init__(self, message: str, sample: int, action: int, why: str) -> None:
        super().__init__(message)
        self.sample, self.action, self.why = sample, action, why


_X = np.array([1.0, 0.0, 0.0])
#: Alg. 1 keeps this far from the bend limit [deg] (the validator checks the limit itself
#: between the samples too).
BEND_MARGIN_DEG = 3.0

#: hold_ok(sample index, slider grasp, configuration, cable polyline) -> bool
HoldCheck = Callable[[int, "SliderGrasp", NDArray[np.float64], NDArray[np.float64]], bool]


@dataclass
class _Check:
    ok: bool
    why: str = ""
    q: NDArray[np.float64] | None = None
    clearance: float | None = None  # cable clearance [m], when the check computed it
    cable: NDArray[np.float64] | None = None


class AMSPlanner:
    """Algorithm 1 over the samples of a master plan."""

    def __init__(self, world: World, gadget: Gadget, rng: np.random.Generator,
                 options: AMSOptions | None = None,
                 slider_arms: Sequence[str] | None = None) -> None:
        """``slider_arms``: the arms that may hold the slider (default: the
        assistant's; the CMS baseline gives the master's left arm)."""
        self.w = world
        held = gadget.holding_arm()  # a hand-held gadget keeps its hand
        self.slider_arms = tuple(a for a in (slider_arms or world.arms_of("assistant"))
                                 if a != held)
        self.rng = rng
        self.gadget = gadget
        self.opt = options or AMSOptions()
        sc = world.scenario
        self.omega = sc.cable.omega
        self.tol = sc.cable.omega_tolerance
        # a little inside the limit: the motion between two checked samples stays within it
        self.max_bend = sc.cable.max_bend - math.radians(BEND_MARGIN_DEG)
        self.b = sc.cable.slider.offset
        self.dirs = sc.candidate_directions()
        self.hold_dirs = hold_directions(self.dirs)
        self._tcp_box: dict[int, Mat4] = {}

    # --- geometry ---------------------------------------------------------------
    def attach(self, s: Sample) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        T = self.w.attach_frame(s.q, s.T_world_tool)
        return T[:3, 3], T[:3, :3]

    def source(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        hands = {a: self.w.kin.tcp_pose(q, a) for a in self.w.arms_of("assistant")}
        return self.gadget.source(hands)

    def slider_point(self, q: NDArray[np.float64], g: SliderGrasp) -> NDArray[np.float64]:
        """The slider's bottom point s with the slider hand at ``q`` (the box hangs
        b / 2 below the TCP)."""
        T = self.w.kin.tcp_pose(q, g.arm)
        return T[:3, 3] - np.array([0.0, 0.0, self.b / 2])

    def cable_shape(self, t, s, h) -> CableShape:
        """The gadget's cable from the attach point t through the slider at s to h."""
        return self.gadget.predict(t, (s, s + np.array([0.0, 0.0, self.b])), h)

    def cable_jump(self, before: NDArray[np.float64], after: NDArray[np.float64]) -> bool:
        """The cable's length changes by more than ``WINDING_SLACK`` from one slider step
        to the next (polylines), with a gadget that winds on command
        (``over_extension``): its commands are made at the steps only, so within such
        a step the cable would go slack or over-extend past what a command fixes."""
        if "over_extension" not in self.gadget.policies:
            return False
        return abs(CableShape(after).length - CableShape(before).length) > WINDING_SLACK

    def scene(self, s: Sample, g: SliderGrasp, pts: NDArray[np.float64],
              touching: frozenset[str] = frozenset()) -> Scene:
        seg1 = trim_segment(pts[0], pts[1], TRIM_TOOL, TRIM_SLIDER)
        seg2 = trim_segment(pts[2], pts[-1], TRIM_SLIDER, TRIM_SOURCE)
        T_tcp_box = self._tcp_box.get(g.index)
        if T_tcp_box is None:
            T_tcp_box = inv(g.T_slider_tcp)
            T_tcp_box[:3, 3] += T_tcp_box[:3, :3] @ np.array([0.0, 0.0, self.b / 2])
            self._tcp_box[g.index] = T_tcp_box
        return Scene(tool=s.T_world_tool, tool_holders=s.holders, tool_resting=s.near_table,
                     slider=Attached(g.arm, T_tcp_box), cable=(seg1, seg2),
                     cable_touching=touching)

    # --- constraints ----------------------------------------------------------------
    def check(self, s_pt: NDArray[np.float64], sample: Sample, g: SliderGrasp,
              q_warm: NDArray[np.float64], q_arm: NDArray[np.float64] | None = None,
              touching: frozenset[str] = frozenset(), tol: float | None = None,
              first: bool = False, coarse: bool = False, margin: bool = True,
              jump: bool = True) -> _Check:
        """checkConstraints (with IK) or isReusable (``q_arm`` given: no IK).

        ``tol`` overrides the tool-slider distance tolerance (transition steps lie
        off the candidate sphere). ``first``: the first pose of a sequence (the
        assistant gets there by a free move): IK with restarts, no joint-jump limit.
        ``coarse``: only the geometric tests (height, distance, bends), no IK.
        ``margin``: require the clearance margin of a newly chosen candidate.
        ``jump``: limit the slider arm's joint change from ``q_warm``."""
        w = self.w
        t, R = self.attach(sample)
        if s_pt[2] < w.table.top + self.opt.min_height:
            return _Check(False, "slider too low")
        mu_ts = s_pt - t
        if abs(float(np.linalg.norm(mu_ts)) - self.omega) > (self.tol if tol is None else tol):
            return _Check(False, "tool-slider distance")
        if angle_between(mu_ts, R[:, 2]) > self.max_bend:
            return _Check(False, "bend at the tool")
        arm = w.kin.arms[g.arm]
        q = sample.q.copy()
        q[arm.q_index] = q_warm[arm.q_index]
        h = self.source(q)
        top = s_pt + np.array([0.0, 0.0, self.b])
        if angle_between(mu_ts, h - top) > self.max_bend:
            return _Check(False, "bend at the slider")
        if coarse:
            return _Check(True)
        if q_arm is None:
            target = AxisTarget(arm.tcp_frame, s_pt + np.array([0.0, 0.0, self.b / 2]), _X,
                                np.array([0.0, 0.0, g.up]))
            res = w.ik.solve(q, [target], [g.arm],
                             IKOptions(max_iterations=40, restarts=3 if first else 0), self.rng)
            if not res.converged:
                return _Check(False, "no IK for the slider hand")
            q = res.q
        else:
            q[arm.q_index] = q_arm
        if jump and not first and (np.max(np.abs(q[arm.q_index] - q_warm[arm.q_index]))
                                   > self.opt.max_joint_step):
            return _Check(False, "slider arm joint jump")
        h = self.source(q)
        shape = self.cable_shape(t, s_pt, h)
        refused = self.gadget.check_shape(shape)
        if refused:
            return _Check(False, f"gadget: {refused}")
        pts = shape.points
        scene = self.scene(sample, g, pts, touching)
        if w.collision.in_collision(q, scene):
            return _Check(False, "collision")
        if jump and not first and q_arm is None and self.sweep_collides(q_warm, q, arm, scene):
            return _Check(False, "slider arm sweep collides")
        clearance = None
        if margin and q_arm is None and not first and self.opt.margin > 0:
            c1, c2 = (self.w.collision.segment_clearance(q, scene, p0, p1).distance
                      for p0, p1 in scene.cable)
            clearance = min(c1, c2)
            if c2 < self.opt.margin or (c1 < self.opt.margin
                                         and self._exit_clearance(q, scene) < self.opt.margin):
                return _Check(False, "cable clearance below the margin")
        return _Check(True, q=q, cable=pts, clearance=clearance)

    def clearance_of(self, c: _Check, sample: Sample, g: SliderGrasp, touching) -> float:
        """Cable clearance of a passed check (reusing it when the check computed it)."""
        if c.clearance is not None:
            return c.clearance
        return self._clearance(c.q, self.scene(sample, g, c.cable, touching))

    def _clearance(self, q, scene: Scene) -> float:
        c = float("inf")
        for p0, p1 in scene.cable:
            c = min(c, self.w.collision.segment_clearance(q, scene, p0, p1).distance)
        return c

    def sweep_collides(self, q_from, q_to, arm, scene: Scene) -> bool:
        """The slider arm's straight joint move from the previous step (the master and
        the cable as at this sample) hits something in between (checked every
        ``sweep_step`` rad; the end itself is checked by the caller)."""
        a, b = q_from[arm.q_index], q_to[arm.q_index]
        n = int(np.ceil(np.max(np.abs(b - a)) / self.opt.sweep_step))
        q = q_to.copy()
        for k in range(1, n):
            q[arm.q_index] = a + (b - a) * (k / n)
            if self.w.collision.in_collision(q, scene):
                return True
        return False

    def _exit_clearance(self, q, scene: Scene) -> float:
        """Clearance of segment 1 beyond the exit zone (MARGIN_EXIT from the tool):
        the clearance margin is not asked of the cable where it leaves the tool."""
        p0, p1 = scene.cable[0]
        d = p1 - p0
        length = float(np.linalg.norm(d))
        skip = MARGIN_EXIT - TRIM_TOOL
        if length <= skip + 1e-3:
            return float("inf")
        return self.w.collision.segment_clearance(q, scene, p0 + d * (skip / length), p1).distance

    def _why_collision(self, q, sample, g, pts, touching) -> str:
        contacts = self.w.collision.contacts(q, self.scene(sample, g, pts, touching))
        return f"collision {contacts[0]}" if contacts else "collision"

    # --- Algorithm 1 ------------------------------------------------------------------
    def plan(self, samples: Sequence[Sample], q_start: NDArray[np.float64],
             held: Sequence[bool] | None = None, exclude: frozenset[int] = frozenset(),
             hold_ok: HoldCheck | None = None) -> AssistantPlan:
        """Slider poses and assistant configurations for every sample.

        Args:
            samples: The master's samples.
            q_start: Configuration whose assistant joints warm-start the first IK.
            held: Per sample, True while the assistant's free hand holds the cable
                (tension hold): the slider must not move and the free hand may
                touch the cable.
            exclude: Indices of slider grasps not to try (a later stage that cannot
                use a plan asks for one with another grasp).
            hold_ok: Asked at the last sample before each hold window (the slider
                stays put through it) whether the free hand can grab the cable from
                there; candidates it refuses are taken only when nothing else works.

        Raises:
            PlanningFailed: no slider grasp works; names the sample index and the
                constraint that failed most there.
        """
        n = len(self.dirs)
        frozen = list(held) if held is not None else [False] * len(samples)
        grasps = self.grasp_order(samples)
        worst: tuple[int, str, SliderGrasp | None] = (-1, "", None)
        tried = 0
        for g in grasps:
            if g.index in exclude:
                continue
            tried += 1
            free = self.free_arm(g)
            touching = [frozenset({free}) if f and free else frozenset() for f in frozen]
            steps, why_fail = self._run(g, samples, q_start, frozen, touching, n, hold_ok)
            if steps is not None:
                clear = min(s.clearance for s in steps)
                reused = sum(s.candidate < 0 and not s.transition for s in steps)
                return AssistantPlan(g, free, tuple(steps), reused, tried, clear)
            if why_fail[0] > worst[0]:
                worst = (*why_fail, g)
        at, why, g = worst
        action = samples[at].action if 0 <= at < len(samples) else -1
        raise AssistantFailed(
            f"assistant: no slider grasp keeps the cable clear; the best ({g.arm if g else '?'}"
            f", grasp {g.index if g else '?'}) failed at sample {at} (action {action}): {why}",
            at, action, why)

    def grasp_order(self, samples: Sequence[Sample]) -> list[SliderGrasp]:
        """The slider grasps, the arm whose shoulder is nearer the tool on average
        first (it reaches over the tool without crossing its other arm); stable."""
        kin = self.w.kin
        q = self.w.home
        pts = np.array([self.attach(s)[0] for s in samples[::10]])

        def far(g: SliderGrasp) -> float:
            shoulder = kin.frame_pose(q, kin.arms[g.arm].joints[0])[:3, 3]
            return float(np.mean(np.linalg.norm(pts - shoulder, axis=1)))

        return sorted(slider_grasps(self.w, self.slider_arms), key=far)

    def free_arm(self, g: SliderGrasp) -> str | None:
        """The assistant's other arm when it holds the slider (None otherwise)."""
        if g.arm not in self.w.arms_of("assistant"):
            return None
        other = next(a for a in self.w.arms_of("assistant") if a != g.arm)
        return None if other == self.gadget.holding_arm() else other

    def _run(self, g: SliderGrasp, samples: Sequence[Sample], q_start, frozen, touching,
             n: int, hold_ok: HoldCheck | None = None):
        w = self.w
        idx = w.kin.arms[g.arm].q_index
        steps: list[AssistantSample] = []
        q_prev = np.array(q_start, dtype=float, copy=True)
        s_prev: NDArray[np.float64] | None = None
        i_last = 0
        for k, sample in enumerate(samples):
            t, R = self.attach(sample)
            found: _Check | None = None
            fallback = None
            chosen = -1
            tally: Counter = Counter()
            entering = hold_ok is not None and k + 1 < len(samples) and frozen[k + 1]
            if not frozen[k]:
                order = nexti(i_last, n)
                if entering:  # the slider stays through the window: more places to try
                    order = itertools.chain(order, range(n, n + len(self.hold_dirs)))
                for i in order:
                    d = self.dirs[i] if i < n else self.hold_dirs[i - n]
                    s_pt = t + self.omega * (R @ d)
                    trans: list[AssistantSample] = []
                    far = s_prev is not None and np.linalg.norm(s_pt - s_prev) > self.opt.step
                    # the candidate itself first (cheap); for a far one, the joint jump
                    # is left to the transition below
                    c = self.check(s_pt, sample, g, q_prev, touching=touching[k],
                                   first=s_prev is None, jump=not far)
                    cable_prev = steps[-1].cable if steps else None
                    if c.ok and far:
                        # move the slider there in IK steps (the master waits)
                        tr = self._transition(s_prev, s_pt, sample, g, q_prev, touching[k],
                                              cable_prev)
                        if tr is None:
                            tally["slider move between samples"] += 1
                            continue
                        trans = tr
                        if trans:
                            c = self.check(s_pt, sample, g, self._q_from(trans[-1], sample, g),
                                           touching=touching[k])
                    last = trans[-1].cable if trans else cable_prev
                    if c.ok and last is not None and self.cable_jump(last, c.cable):
                        tally["cable length jump (winding)"] += 1
                        continue
                    if c.ok and entering:
                        if not hold_ok(k, g, c.q, c.cable):  # type: ignore[misc]
                            fallback = fallback or (c, i, s_pt, trans)
                            tally["no tension hold from there"] += 1
                            continue
                    elif c.ok and not self._holds_ahead(s_pt, samples, k, g, c.q, touching):
                        # valid now but not a little later: keep it only as a fallback,
                        # so the slider changes side while there is room to move
                        fallback = fallback or (c, i, s_pt, trans)
                        tally["fails ahead"] += 1
                        continue
                    if c.ok:
                        steps.extend(trans)
                        found, chosen = c, i
                        i_last = i if i < n else i_last
                        s_cur = s_pt
                        break
                    tally[c.why] += 1
                if found is None and fallback is not None and not self._reusable(
                        s_prev, sample, g, q_prev, touching[k]):
                    c, i, s_cur, trans = fallback
                    steps.extend(trans)
                    found, chosen = c, i
                    i_last = i if i < n else i_last
            if found is None:
                if s_prev is None:
                    return None, (k, self._summary(tally))
                c = self.check(s_prev, sample, g, q_prev, q_arm=q_prev[idx], touching=touching[k])
                if c.ok and steps and self.cable_jump(steps[-1].cable, c.cable):
                    c = _Check(False, "cable length jump (winding)")
                if not c.ok:
                    why = c.why
                    if why == "collision":
                        why = self._why_collision(q_prev, sample, g, self.cable_shape(
                            t, s_prev, self.source(q_prev)).points, touching[k])
                    reason = ("cable held, the slider cannot move: " if frozen[k] else
                              "no candidate and the previous pose is not reusable: ")
                    return None, (k, reason + (self._summary(tally) + "; reuse: " if tally
                                               else "") + why)
                found, s_cur = c, s_prev
            q_prev = found.q
            clear = self.clearance_of(found, sample, g, touching[k])
            steps.append(AssistantSample(k, False, found.q[idx].copy(), s_cur.copy(),
                                         found.cable, chosen, clear))
            s_prev = s_cur
        return steps, (len(samples), "")

    def _holds_ahead(self, s_pt, samples, k, g, q, touching) -> bool:
        """The slider kept at s_pt (assistant at q) still passes ``lookahead`` samples on."""
        if self.opt.lookahead <= 0:
            return True
        j = min(k + self.opt.lookahead, len(samples) - 1)
        if j == k:
            return True
        qa = q[self.w.kin.arms[g.arm].q_index]
        return self.check(s_pt, samples[j], g, q, q_arm=qa, touching=touching[j]).ok

    def _reusable(self, s_prev, sample, g, q_prev, touching) -> bool:
        if s_prev is None:
            return False
        qa = q_prev[self.w.kin.arms[g.arm].q_index]
        return self.check(s_prev, sample, g, q_prev, q_arm=qa, touching=touching).ok

    def _q_from(self, step: AssistantSample, sample: Sample, g: SliderGrasp):
        q = sample.q.copy()
        q[self.w.kin.arms[g.arm].q_index] = step.q_arm
        return q

    def _transition(self, s0, s1, sample: Sample, g: SliderGrasp, q_prev, touching,
                    cable_prev=None):
        """Slider move s0 -> s1 in IK steps with the master at ``sample`` (``cable_prev``:
        the cable at the step before, see :meth:`cable_jump`): around the
        tool's attach point t on the sphere (direction by SLERP, radius linear), so
        the slider keeps its distance from the tool instead of cutting past it."""
        t, _ = self.attach(sample)
        a, b = s0 - t, s1 - t
        ra, rb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
        ua, ub = a / ra, b / rb
        ang = math.acos(max(-1.0, min(1.0, float(ua @ ub))))
        length = max(ang * max(ra, rb), abs(rb - ra), float(np.linalg.norm(s1 - s0)))
        n_steps = math.ceil(length / self.opt.step)
        out = []
        q = q_prev
        idx = self.w.kin.arms[g.arm].q_index
        for j in range(1, n_steps):
            tau = j / n_steps
            if ang > 1e-6:
                u = (math.sin((1 - tau) * ang) * ua + math.sin(tau * ang) * ub) / math.sin(ang)
            else:
                u = ua
            s_pt = t + ((1 - tau) * ra + tau * rb) * u
            # a point of the move may sit inside the candidate sphere: only the
            # candidates themselves are bound to omega; no clearance margin either
            c = self.check(s_pt, sample, g, q, touching=touching, tol=self.omega, margin=False)
            if not c.ok or (cable_prev is not None and self.cable_jump(cable_prev, c.cable)):
                return None
            cable_prev = c.cable
            q = c.q
            out.append(AssistantSample(sample.index, True, q[idx].copy(), s_pt.copy(), c.cable,
                                       -1, self.clearance_of(c, sample, g, touching)))
        return out

    @staticmethod
    def _summary(tally: Counter) -> str:
        return ", ".join(f"{k}: {v}" for k, v in tally.most_common()) or "no candidate"

