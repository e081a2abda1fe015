"""The assistant motion sequence (AMS): the paper's Algorithm 1.

For every sample l of the master's plan (tool attach point t, attach frame
rotation R), the slider candidates are ``s_i = t + omega_i R d_i``
(:mod:`tamp_tether.cable.candidates`: the paper's 13 directions at one omega, or
the wide preset, which also turns the slider hand about the cable). They are
tried in the preset's order after the last chosen one (the paper's i_last,
i_last + 1, i_last - 1, i_last + 2, ...; nearest first for the wide preset) and
the first that passes :meth:`AMSPlanner.check` is taken: assistant IK for the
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
which keeps it close to the previous step, unless the candidate sets a roll (the
slider move to it then turns the hand too).
"""

from __future__ import annotations

import itertools
import logging
import math
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tamp_tether import deadline
from tamp_tether.cable.candidates import BEND_MARGIN_DEG, Candidates, slider_candidates
from tamp_tether.cable.ends import (
    MARGIN_EXIT,
    TRIM_SLIDER,
    TRIM_SOURCE,
    TRIM_TOOL,
    WINDING_SLACK,
)
from tamp_tether.cable.resume import Digests, Marks, digests
from tamp_tether.cable.slider import (
    AMSOptions,
    AssistantPlan,
    AssistantSample,
    SliderGrasp,
    slider_grasps,
)
from tamp_tether.errors import PlanningFailed
from tamp_tether.gadgets.api import CableShape, Gadget
from tamp_tether.geometry import Mat4, angle_between, inv, trim_segment
from tamp_tether.task.trajectory import Sample
from tamp_tether.world.collision import Attached, Scene
from tamp_tether.world.ik import AxisTarget, IKOptions, PoseTarget
from tamp_tether.world.world import World

log = logging.getLogger(__name__)


class AssistantFailed(PlanningFailed):
    """No slider motion keeps the cable clear. Attributes: sample and action (indices
    into the master's plan) where the best slider grasp got stuck; why."""

    def __init__(self, message: str, sample: int, action: int, why: str) -> None:
        super().__init__(message)
        self.sample, self.action, self.why = sample, action, why


_X = np.array([1.0, 0.0, 0.0])
#: Largest turn of the slider hand about the vertical between two steps of a slider
#: move [rad] (a candidate with a roll farther than this from the hand is moved to).
YAW_STEP = 0.12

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
        self.candidates: Candidates = slider_candidates(sc.cable)
        #: tried after the candidates at the last sample before a tension hold
        self.hold_extras: Candidates = self.candidates.hold_extras(self.omega)
        self._tcp_box: dict[int, Mat4] = {}
        #: per slider grasp, its last run (a replan of the master resumes from it)
        self.memo: dict[int, Marks] = {}
        #: master samples Alg. 1 has gone through (resumed runs count from where they resume)
        self.evaluated = 0
        self._shoulders: dict[str, NDArray[np.float64]] = {}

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

    def candidate(self, i: int) -> tuple[Candidates, int]:
        """Candidate ``i`` of Alg. 1's numbering: the preset's, then the hold extras."""
        n = len(self.candidates)
        return (self.candidates, i) if i < n else (self.hold_extras, i - n)

    def candidate_yaw(self, s_pt: NDArray[np.float64], g: SliderGrasp,
                      roll: float | None) -> float | None:
        """Azimuth [rad] of the slider hand's approach axis for a candidate's ``roll``
        (from the horizontal direction shoulder -> slider), None for a free roll."""
        if roll is None:
            return None
        sh = self._shoulders.get(g.arm)
        if sh is None:
            sh = self.w.kin.frame_pose(self.w.home, self.w.kin.arms[g.arm].joints[0])[:3, 3]
            self._shoulders[g.arm] = sh
        d = s_pt - sh
        return math.atan2(float(d[1]), float(d[0])) + roll

    def hand_yaw(self, q: NDArray[np.float64], g: SliderGrasp) -> float:
        """Azimuth [rad] of the slider hand's approach axis at ``q``."""
        z = self.w.kin.tcp_pose(q, g.arm)[:3, 2]
        return math.atan2(float(z[1]), float(z[0]))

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
              jump: bool = True, yaw: float | None = None) -> _Check:
        """checkConstraints (with IK) or isReusable (``q_arm`` given: no IK).

        ``tol`` overrides the tool-slider distance tolerance (transition steps lie
        off the candidate sphere). ``first``: the first pose of a sequence (the
        assistant gets there by a free move): IK with restarts, no joint-jump limit.
        ``coarse``: only the geometric tests (height, distance, bends), no IK.
        ``margin``: require the clearance margin of a newly chosen candidate.
        ``jump``: limit the slider arm's joint change from ``q_warm``. ``yaw``: the
        azimuth [rad] of the hand's approach axis (None: free about the vertical)."""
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
            centre = s_pt + np.array([0.0, 0.0, self.b / 2])
            if yaw is None:
                target = AxisTarget(arm.tcp_frame, centre, _X, np.array([0.0, 0.0, g.up]))
            else:
                target = PoseTarget(arm.tcp_frame, _tcp_pose(centre, g.up, yaw))
            ik_opt = IKOptions(max_iterations=40, restarts=3 if first else 0)
            try:
                res = w.ik.solve(q, [target], [g.arm], ik_opt, self.rng)
            except RuntimeError:
                if yaw is not None:
                    raise
                # placo's axis task gives a NaN step when the warm start meets the axis
                # exactly (as after a candidate with a set roll): the same slider pose
                # with the hand's present turn is a solution of the free one
                target = PoseTarget(arm.tcp_frame, _tcp_pose(centre, g.up, self.hand_yaw(q, g)))
                res = w.ik.solve(q, [target], [g.arm], ik_opt, self.rng)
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
        frozen = list(held) if held is not None else [False] * len(samples)
        grasps = self.grasp_order(samples)
        worst: tuple[int, str, SliderGrasp | None] = (-1, "", None)
        tried = 0
        dig = digests(samples, frozen, self.opt.lookahead, q_start)
        for g in grasps:
            if g.index in exclude:
                continue
            tried += 1
            free = self.free_arm(g)
            touching = [frozenset({free}) if f and free else frozenset() for f in frozen]
            steps, why_fail = self._attempt(g, samples, q_start, frozen, touching, hold_ok, dig)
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

    def _attempt(self, g: SliderGrasp, samples: Sequence[Sample], q_start, frozen, touching,
                 hold_ok: HoldCheck | None, dig: Digests):
        """Alg. 1 with slider grasp g, from where its last run's state still holds.

        A run resumed past the master's change that gets stuck in the first changed
        action blames the state it entered with: the grasp is run again from the
        first sample, its first pose solved from a random arm configuration (the
        master's replan alone cannot get the slider out of a dead end it entered
        earlier). Returns (steps, None) or (None, (sample, why))."""
        memo = self.memo.get(g.index)
        if memo is not None and memo.failed_at is not None and memo.digests == dig:
            return None, (memo.failed_at, memo.why)  # the same inputs: the same dead end
        k0 = memo.resume_point(dig) if memo is not None else 0
        restarts = memo.restarts if memo is not None else 0
        marks = Marks(dig, restarts=restarts)
        steps, fail = self._run(g, samples, q_start, frozen, touching, hold_ok, marks,
                                memo if k0 > 0 else None, k0)
        if steps is None and k0 > 0 and memo is not None:
            changed = min(memo.digests.first_difference(dig), len(samples) - 1)
            if samples[fail[0]].action == samples[changed].action:
                log.debug("Alg. 1 (slider grasp %d) resumed at sample %d is stuck at %d in the "
                          "first changed action: run again afresh", g.index, k0, fail[0])
                again = Marks(dig, restarts=restarts + 1)
                steps, fail2 = self._run(g, samples, q_start, frozen, touching, hold_ok, again,
                                         random_start=True)
                marks = again
                fail = fail2 if steps is not None or fail2[0] >= fail[0] else fail
        self.memo[g.index] = marks
        return steps, fail

    def _run(self, g: SliderGrasp, samples: Sequence[Sample], q_start, frozen, touching,
             hold_ok: HoldCheck | None, marks: Marks, resume: Marks | None = None,
             k0: int = 0, random_start: bool = False):
        """One run of Alg. 1 with slider grasp g, its state recorded in ``marks``;
        from sample k0 with the state ``resume`` recorded there, or from the first
        sample (``random_start``: its IK warm-started from a random arm configuration)."""
        w = self.w
        n = len(self.candidates)
        idx = w.kin.arms[g.arm].q_index
        steps: list[AssistantSample] = marks.steps
        q_prev = np.array(q_start, dtype=float, copy=True)
        if random_start:
            arm = w.kin.arms[g.arm]
            q_prev[idx] = self.rng.uniform(arm.lower, arm.upper)
        s_prev: NDArray[np.float64] | None = None
        i_last = 0
        if resume is not None:
            n_steps, q_prev, s_prev, i_last = resume.states[k0]
            steps.extend(resume.steps[:n_steps])
            marks.states.extend(resume.states[:k0])
        for k in range(k0, len(samples)):
            sample = samples[k]
            marks.states.append((len(steps), q_prev, s_prev, i_last))
            self.evaluated += 1
            deadline.check(f"Alg. 1 (slider grasp {g.index}) at master sample {sample.index}")
            t, R = self.attach(sample)
            found: _Check | None = None
            fallback = None
            chosen = -1
            tally: Counter = Counter()
            entering = hold_ok is not None and k + 1 < len(samples) and frozen[k + 1]
            kept: _Check | None = None  # the previous pose at this sample, when needed
            if not frozen[k]:
                order: Iterable[int] = self.candidates.order(i_last)
                if entering:  # the slider stays through the window: more places to try
                    order = itertools.chain(order, range(n, n + len(self.hold_extras)))
                yaw_prev: float | None = None  # the hand's turn at q_prev, when needed
                for i in order:
                    cs, j = self.candidate(i)
                    s_pt = cs.point(j, t, R)
                    yaw = self.candidate_yaw(s_pt, g, cs.rolls[j])
                    trans: list[AssistantSample] = []
                    far = s_prev is not None and np.linalg.norm(s_pt - s_prev) > self.opt.step
                    if yaw is not None and s_prev is not None and not far:
                        if yaw_prev is None:
                            yaw_prev = self.hand_yaw(q_prev, g)
                        far = abs(_wrap(yaw - yaw_prev)) > YAW_STEP  # the hand turns there
                    # the candidate itself first (cheap); for a far one, the joint jump
                    # is left to the transition below
                    c = self.check(s_pt, sample, g, q_prev, touching=touching[k],
                                   first=s_prev is None, jump=not far, yaw=yaw)
                    cable_prev = steps[-1].cable if steps else None
                    if c.ok and far:
                        # the master arrives here with the slider where it was, then waits
                        # while the slider moves there in IK steps
                        if kept is None:
                            kept = self._kept(s_prev, sample, g, q_prev, touching[k])
                        arrive = self._no_jump(kept, steps)
                        if not arrive.ok:
                            tally[f"master arrives with the slider kept: {arrive.why}"] += 1
                            continue
                        tr = self._transition(s_prev, s_pt, sample, g, q_prev, touching[k],
                                              cable_prev, yaw)
                        if tr is None:
                            tally["slider move between samples"] += 1
                            continue
                        trans = tr
                        if trans:
                            c = self.check(s_pt, sample, g, self._q_from(trans[-1], sample, g),
                                           touching=touching[k], yaw=yaw)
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
                if found is None and fallback is not None:
                    if kept is None:
                        kept = self._kept(s_prev, sample, g, q_prev, touching[k])
                    if not kept.ok:
                        c, i, s_cur, trans = fallback
                        steps.extend(trans)
                        found, chosen = c, i
                        i_last = i if i < n else i_last
            if found is None:
                if s_prev is None:
                    return self._stuck(marks, k, self._summary(tally))
                if kept is None:
                    kept = self._kept(s_prev, sample, g, q_prev, touching[k])
                c = self._no_jump(kept, steps)
                if not c.ok:
                    why = c.why
                    if why == "collision":
                        why = self._why_collision(q_prev, sample, g, self.cable_shape(
                            t, s_prev, self.source(q_prev)).points, touching[k])
                    reason = ("cable held, the slider cannot move: " if frozen[k] else
                              "no candidate and the previous pose is not reusable: ")
                    return self._stuck(marks, k, reason + (self._summary(tally) + "; reuse: "
                                                           if tally else "") + why)
                found, s_cur = c, s_prev
            q_prev = found.q
            clear = self.clearance_of(found, sample, g, touching[k])
            steps.append(AssistantSample(k, False, found.q[idx].copy(), s_cur.copy(),
                                         found.cable, chosen, clear))
            s_prev = s_cur
        return steps, None

    def _stuck(self, marks: Marks, k: int, why: str):
        marks.failed_at, marks.why = k, why
        return None, (k, why)

    def _holds_ahead(self, s_pt, samples, k, g, q, touching) -> bool:
        """The slider kept at s_pt (assistant at q) still passes ``lookahead`` samples on."""
        if self.opt.lookahead <= 0:
            return True
        j = min(k + self.opt.lookahead, len(samples) - 1)
        if j == k:
            return True
        qa = q[self.w.kin.arms[g.arm].q_index]
        return self.check(s_pt, samples[j], g, q, q_arm=qa, touching=touching[j]).ok

    def _kept(self, s_prev, sample, g, q_prev, touching) -> _Check:
        """isReusable: the previous slider pose and arm configuration at this sample."""
        if s_prev is None:
            return _Check(False, "no previous pose")
        return self.check(s_prev, sample, g, q_prev,
                          q_arm=q_prev[self.w.kin.arms[g.arm].q_index], touching=touching)

    def _no_jump(self, c: _Check, steps: Sequence[AssistantSample]) -> _Check:
        """``c`` unless its cable's length jumps from the last step's (winding)."""
        if c.ok and steps and self.cable_jump(steps[-1].cable, c.cable):
            return _Check(False, "cable length jump (winding)")
        return c

    def _q_from(self, step: AssistantSample, sample: Sample, g: SliderGrasp):
        q = sample.q.copy()
        q[self.w.kin.arms[g.arm].q_index] = step.q_arm
        return q

    def _transition(self, s0, s1, sample: Sample, g: SliderGrasp, q_prev, touching,
                    cable_prev=None, yaw: float | None = None):
        """Slider move s0 -> s1 in IK steps with the master at ``sample`` (``cable_prev``:
        the cable at the step before, see :meth:`cable_jump`): around the
        tool's attach point t on the sphere (direction by SLERP, radius linear), so
        the slider keeps its distance from the tool instead of cutting past it.
        ``yaw``: the hand's turn at s1 [rad] (a candidate's roll), reached linearly from
        its turn at ``q_prev`` in steps of at most :data:`YAW_STEP`; None: free."""
        t, _ = self.attach(sample)
        a, b = s0 - t, s1 - t
        ra, rb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
        ua, ub = a / ra, b / rb
        ang = math.acos(max(-1.0, min(1.0, float(ua @ ub))))
        length = max(ang * max(ra, rb), abs(rb - ra), float(np.linalg.norm(s1 - s0)))
        y0 = dy = 0.0
        if yaw is not None:
            y0 = self.hand_yaw(q_prev, g)
            dy = _wrap(yaw - y0)
        n_steps = math.ceil(max(length / self.opt.step, abs(dy) / YAW_STEP))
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
            c = self.check(s_pt, sample, g, q, touching=touching, tol=self.omega, margin=False,
                           yaw=None if yaw is None else y0 + tau * dy)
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


def _wrap(a: float) -> float:
    """An angle in (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


def _tcp_pose(centre: NDArray[np.float64], up: float, yaw: float) -> Mat4:
    """The slider hand's TCP at the slider centre: x axis vertical (``up``), approach z
    horizontal at azimuth ``yaw`` [rad] (as :attr:`SliderGrasp.T_slider_tcp`)."""
    T = np.eye(4)
    x = np.array([0.0, 0.0, up])
    z = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, centre
    return T
