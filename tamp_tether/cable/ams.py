"""The assistant motion sequence (AMS): the paper's Algorithm 1.

For every sample l of the master's plan (tool attach point t, attach frame
rotation R), the slider candidates are ``s_i = t + omega_i R d_i``
(:mod:`tamp_tether.cable.candidates`: the paper's 13 directions at one omega, or
the wide preset, which also turns the slider hand about the cable). They are
tried in the preset's order after the last chosen one (the paper's i_last,
i_last + 1, i_last - 1, i_last + 2, ...; nearest first for the wide preset) and
the first that passes :meth:`tamp_tether.cable.checks.CableChecks.check` is
taken: assistant IK for the slider-holding hand with the current slider grasp,
both cable segments collision-free against both robots, the tool, the table and the obstacles,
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

import numpy as np
from numpy.typing import NDArray

from tamp_tether import deadline
from tamp_tether.cable.candidates import Candidates, slider_candidates
from tamp_tether.cable.checks import CableChecks, Check
from tamp_tether.cable.resume import Digests, Marks, digests
from tamp_tether.cable.slider import AssistantPlan, AssistantSample, SliderGrasp, slider_grasps
from tamp_tether.errors import PlanningFailed
from tamp_tether.task.trajectory import Sample

log = logging.getLogger(__name__)


class AssistantFailed(PlanningFailed):
    """No slider motion keeps the cable clear. Attributes: sample and action (indices
    into the master's plan) where the best slider grasp got stuck; why."""

    def __init__(self, message: str, sample: int, action: int, why: str) -> None:
        super().__init__(message)
        self.sample, self.action, self.why = sample, action, why


#: Largest turn of the slider hand about the vertical between two steps of a slider
#: move [rad] (a candidate with a roll farther than this from the hand is moved to).
YAW_STEP = 0.12

#: hold_ok(sample index, slider grasp, configuration, cable polyline) -> bool
HoldCheck = Callable[[int, "SliderGrasp", NDArray[np.float64], NDArray[np.float64]], bool]


class AMSPlanner:
    """Algorithm 1 over the samples of a master plan."""

    def __init__(self, checks: CableChecks) -> None:
        """``checks``: the constraints Alg. 1 asks of every candidate and reused pose."""
        self.checks = checks
        self.w = checks.w
        self.opt = checks.opt
        self.candidates: Candidates = slider_candidates(self.w.scenario.cable)
        #: tried after the candidates at the last sample before a tension hold
        self.hold_extras: Candidates = self.candidates.hold_extras(checks.omega)
        #: per slider grasp, its last run (a replan of the master resumes from it)
        self.memo: dict[int, Marks] = {}
        #: master samples Alg. 1 has gone through (resumed runs count from where they resume)
        self.evaluated = 0

    def candidate(self, i: int) -> tuple[Candidates, int]:
        """Candidate ``i`` of Alg. 1's numbering: the preset's, then the hold extras."""
        n = len(self.candidates)
        return (self.candidates, i) if i < n else (self.hold_extras, i - n)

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
        ck = self.checks
        frozen = list(held) if held is not None else [False] * len(samples)
        grasps = self.grasp_order(samples)
        worst: tuple[int, str, SliderGrasp | None] = (-1, "", None)
        tried = 0
        dig = digests(samples, frozen, self.opt.lookahead, q_start)
        for g in grasps:
            if g.index in exclude:
                continue
            tried += 1
            free = ck.free_arm(g)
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
        ck = self.checks
        kin = self.w.kin
        q = self.w.home
        pts = np.array([ck.attach(s)[0] for s in samples[::10]])

        def far(g: SliderGrasp) -> float:
            shoulder = kin.frame_pose(q, kin.arms[g.arm].joints[0])[:3, 3]
            return float(np.mean(np.linalg.norm(pts - shoulder, axis=1)))

        return sorted(slider_grasps(self.w, ck.slider_arms), key=far)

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
        ck = self.checks
        w = self.w
        n = len(self.candidates)
        idx = w.kin.arms[g.arm].q_index
        steps: list[AssistantSample] = marks.steps
        q_prev = np.array(q_start, dtype=float, copy=True)
        if random_start:
            arm = w.kin.arms[g.arm]
            q_prev[idx] = ck.rng.uniform(arm.lower, arm.upper)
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
            t, R = ck.attach(sample)
            found: Check | None = None
            fallback = None
            chosen = -1
            tally: Counter = Counter()
            entering = hold_ok is not None and k + 1 < len(samples) and frozen[k + 1]
            kept: Check | None = None  # the previous pose at this sample, when needed
            if not frozen[k]:
                order: Iterable[int] = self.candidates.order(i_last)
                if entering:  # the slider stays through the window: more places to try
                    order = itertools.chain(order, range(n, n + len(self.hold_extras)))
                yaw_prev: float | None = None  # the hand's turn at q_prev, when needed
                for i in order:
                    cs, j = self.candidate(i)
                    s_pt = cs.point(j, t, R)
                    yaw = ck.candidate_yaw(s_pt, g, cs.rolls[j])
                    trans: list[AssistantSample] = []
                    far = s_prev is not None and np.linalg.norm(s_pt - s_prev) > self.opt.step
                    if yaw is not None and s_prev is not None and not far:
                        if yaw_prev is None:
                            yaw_prev = ck.hand_yaw(q_prev, g)
                        far = abs(_wrap(yaw - yaw_prev)) > YAW_STEP  # the hand turns there
                    # the candidate itself first (cheap); for a far one, the joint jump
                    # is left to the transition below
                    c = ck.check(s_pt, sample, g, q_prev, touching=touching[k],
                                   first=s_prev is None, jump=not far, yaw=yaw)
                    cable_prev = steps[-1].cable if steps else None
                    if c.ok and far:
                        # the master arrives here with the slider where it was, then waits
                        # while the slider moves there in IK steps
                        if kept is None:
                            kept = ck.kept(s_prev, sample, g, q_prev, touching[k])
                        arrive = ck.no_jump(kept, steps)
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
                            c = ck.check(s_pt, sample, g, ck.q_from(trans[-1], sample, g),
                                           touching=touching[k], yaw=yaw)
                    last = trans[-1].cable if trans else cable_prev
                    if c.ok and last is not None and ck.cable_jump(last, c.cable):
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
                        kept = ck.kept(s_prev, sample, g, q_prev, touching[k])
                    if not kept.ok:
                        c, i, s_cur, trans = fallback
                        steps.extend(trans)
                        found, chosen = c, i
                        i_last = i if i < n else i_last
            if found is None:
                if s_prev is None:
                    return self._stuck(marks, k, self._summary(tally))
                if kept is None:
                    kept = ck.kept(s_prev, sample, g, q_prev, touching[k])
                c = ck.no_jump(kept, steps)
                if not c.ok:
                    why = c.why
                    if why == "collision":
                        why = ck.why_collision(q_prev, sample, g, ck.cable_shape(
                            t, s_prev, ck.source(q_prev)).points, touching[k])
                    reason = ("cable held, the slider cannot move: " if frozen[k] else
                              "no candidate and the previous pose is not reusable: ")
                    return self._stuck(marks, k, reason + (self._summary(tally) + "; reuse: "
                                                           if tally else "") + why)
                found, s_cur = c, s_prev
            q_prev = found.q
            clear = ck.clearance_of(found, sample, g, touching[k])
            steps.append(AssistantSample(k, False, found.q[idx].copy(), s_cur.copy(),
                                         found.cable, chosen, clear))
            s_prev = s_cur
        return steps, None

    def _stuck(self, marks: Marks, k: int, why: str):
        marks.failed_at, marks.why = k, why
        return None, (k, why)

    def _holds_ahead(self, s_pt, samples, k, g, q, touching) -> bool:
        """The slider kept at s_pt (assistant at q) still passes ``lookahead`` samples on."""
        ck = self.checks
        if self.opt.lookahead <= 0:
            return True
        j = min(k + self.opt.lookahead, len(samples) - 1)
        if j == k:
            return True
        qa = q[self.w.kin.arms[g.arm].q_index]
        return ck.check(s_pt, samples[j], g, q, q_arm=qa, touching=touching[j]).ok

    def _transition(self, s0, s1, sample: Sample, g: SliderGrasp, q_prev, touching,
                    cable_prev=None, yaw: float | None = None):
        """Slider move s0 -> s1 in IK steps with the master at ``sample`` (``cable_prev``:
        the cable at the step before, see :meth:`cable_jump`): around the
        tool's attach point t on the sphere (direction by SLERP, radius linear), so
        the slider keeps its distance from the tool instead of cutting past it.
        ``yaw``: the hand's turn at s1 [rad] (a candidate's roll), reached linearly from
        its turn at ``q_prev`` in steps of at most :data:`YAW_STEP`; None: free."""
        ck = self.checks
        t, _ = ck.attach(sample)
        a, b = s0 - t, s1 - t
        ra, rb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
        ua, ub = a / ra, b / rb
        ang = math.acos(max(-1.0, min(1.0, float(ua @ ub))))
        length = max(ang * max(ra, rb), abs(rb - ra), float(np.linalg.norm(s1 - s0)))
        y0 = dy = 0.0
        if yaw is not None:
            y0 = ck.hand_yaw(q_prev, g)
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
            c = ck.check(s_pt, sample, g, q, touching=touching, tol=ck.omega, margin=False,
                           yaw=None if yaw is None else y0 + tau * dy)
            if not c.ok or (cable_prev is not None and ck.cable_jump(cable_prev, c.cable)):
                return None
            cable_prev = c.cable
            q = c.q
            out.append(AssistantSample(sample.index, True, q[idx].copy(), s_pt.copy(), c.cable,
                                       -1, ck.clearance_of(c, sample, g, touching)))
        return out

    @staticmethod
    def _summary(tally: Counter) -> str:
        return ", ".join(f"{k}: {v}" for k, v in tally.most_common()) or "no candidate"


def _wrap(a: float) -> float:
    """An angle in (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))
