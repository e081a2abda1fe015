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

Beyond the paper, with a gadget that winds on command (the pulley; its motor's time
is the cable's length change) and ``cable.keep_length``, two poses off the
candidates are tried first at every sample: the last slider point carried with the
tool's attach frame and turned about the attach point until the cable is as long as
at the last step (by at most a slider step), then the point carried without the turn
(:meth:`AMSPlanner._steady`). The slider then takes the cable up as the tool goes
down instead of going down with it.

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
from collections.abc import Iterable, Sequence
from contextlib import closing, nullcontext
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from tamp_tether import deadline, forks
from tamp_tether.cable.candidates import Candidates, slider_candidates
from tamp_tether.cable.checks import CableChecks, Check
from tamp_tether.cable.moves import CARRIED, KEPT, STEADY, Here, HoldCheck, SliderMoves
from tamp_tether.cable.resume import Digests, Marks, digests
from tamp_tether.cable.slider import (
    AssistantPlan,
    AssistantSample,
    SliderGrasp,
    chain,
    slider_grasps,
)
from tamp_tether.errors import PlanningFailed
from tamp_tether.gadgets.api import CableShape
from tamp_tether.task.trajectory import Sample

log = logging.getLogger(__name__)


class AssistantFailed(PlanningFailed):
    """No slider motion keeps the cable clear. Attributes: sample and action (indices
    into the master's plan) where the best slider grasp got stuck; why."""

    def __init__(self, message: str, sample: int, action: int, why: str,
                 grab: bool = False) -> None:
        super().__init__(message)
        self.sample, self.action, self.why = sample, action, why
        #: stuck where the free hand cannot grab the cable before the hold window that
        #: starts at ``action`` (as :class:`tamp_tether.cable.hold.HoldFailed`'s ``grab``)
        self.grab = grab


class AssistantBudgetSpent(PlanningFailed):
    """Alg. 1's work budget (:attr:`AMSOptions.max_samples`) is spent: the solve ends
    (the master's replans do not go on). ``at``: the master sample (index, action) it
    was spent at."""

    def __init__(self, budget: int, grasp: int, sample: int, action: int,
                 after: str = "") -> None:
        super().__init__(f"assistant: Alg. 1's work budget is spent ({budget} master samples "
                         f"gone through), with slider grasp {grasp} at master sample {sample} "
                         f"(action {action})" + (f", {after}" if after else ""))
        self.budget, self.grasp = budget, grasp
        self.at = (sample, action)

    def after(self, context: str) -> AssistantBudgetSpent:
        """The same, its message followed by ``context`` (what the solve had done)."""
        return AssistantBudgetSpent(self.budget, self.grasp, *self.at, after=context)


@dataclass
class Attempt:
    """One slider grasp's run of Alg. 1, here or in a child process: what it found and
    what it leaves behind. :meth:`AMSPlanner.plan` keeps it only where a run of the
    grasps one after the other, in their order, would have made it.

    Attributes:
        grasp: The slider grasp.
        steps, fail: The run's steps, or where and why it failed (sample, why).
        marks: The grasp's state for the next replan (None: the one it had).
        trace: (sample index, action) of each master sample it went through.
        refused: The sample the work budget stopped it at (None: not stopped).
        grips: The hold test's answers it found (a child's; here they are kept at once).
        records: Its log records (a child's; here they are written at once).
    """

    grasp: SliderGrasp
    steps: list[AssistantSample] | None = None
    fail: tuple[int, str] | None = None
    marks: Marks | None = None
    trace: list[tuple[int, int]] = field(default_factory=list)
    refused: tuple[int, int] | None = None
    grips: dict = field(default_factory=dict)
    records: list = field(default_factory=list)


#: How far back [samples] Alg. 1 goes from a dead end for a bridge, tried in this order
#: (:meth:`AMSPlanner._bridge`).
BRIDGE_BACK = (1, 2, 4, 8, 16, 32, 64)
#: Samples past the dead end a bridge must carry the slider (so that it does not end
#: where the next sample is a dead end again).
BRIDGE_AHEAD = 8
#: Work budget of the bridges of one run of Alg. 1: candidates tried with IK.
BRIDGE_BUDGET = 600

#: Why Alg. 1 stops at the last sample before a tension hold window when no slider pose
#: there passes the hold test (hold_ok): the free hand could not grab the cable, so the
#: run would only find out in the tension hold stage, after the rest of the samples.
NO_HOLD = "no slider pose from which the free hand can hold the cable: "


class AMSPlanner:
    """Algorithm 1 over the samples of a master plan."""

    def __init__(self, checks: CableChecks, jobs: int = 1) -> None:
        """``checks``: the constraints Alg. 1 asks of every candidate and reused pose.
        ``jobs``: slider grasps run at a time, each in a child process (1: here, one
        after the other); the plans are the same for any number."""
        self.checks = checks
        self.jobs = jobs
        self.w = checks.w
        self.opt = checks.opt
        self.candidates: Candidates = slider_candidates(self.w.scenario.cable)
        self.moves = SliderMoves(checks)
        #: the slider grasps (paper's first, then those that turn the torso), once
        self.grasps: list[SliderGrasp] = slider_grasps(self.w, checks.slider_arms)
        #: tried after the candidates at the last sample before a tension hold
        self.hold_extras: Candidates = self.candidates.hold_extras(checks.omega)
        #: per slider grasp, its last run (a replan of the master resumes from it)
        self.memo: dict[int, Marks] = {}
        #: master samples Alg. 1 has gone through (resumed runs count from where they resume)
        self.evaluated = 0
        #: plan() calls so far; with the grasp, they seed each run's own random stream
        #: (its IK restarts and hold tests), drawn from the checks' seed, not their stream
        self.calls = 0
        seq = checks.rng.bit_generator.seed_seq
        self._seed = (seq.entropy, tuple(seq.spawn_key))
        #: the slider poses off the candidates that keep the cable's length are tried
        #: first (:meth:`_steady`): with a gadget that winds on command and
        #: ``cable.keep_length``
        self.keep_length = checks.winds and self.w.scenario.cable.keep_length

    def candidate(self, i: int) -> tuple[Candidates, int]:
        """Candidate ``i`` of Alg. 1's numbering: the preset's, then the hold extras."""
        n = len(self.candidates)
        return (self.candidates, i) if i < n else (self.hold_extras, i - n)

    def plan(self, samples: Sequence[Sample], q_start: NDArray[np.float64],
             held: Sequence[bool] | None = None, exclude: frozenset[int] = frozenset(),
             hold_ok: HoldCheck | None = None, turned: bool = False) -> AssistantPlan:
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
                there; when no candidate and not the kept pose passes it, the run stops
                there (:data:`NO_HOLD`).
            turned: Also try the slider grasps that turn the assistant's torso
                (after the paper's; :func:`tamp_tether.cable.slider.slider_grasps`).

        Raises:
            PlanningFailed: no slider grasp works; names the sample index and the
                constraint that failed most there.
        """
        ck = self.checks
        frozen = list(held) if held is not None else [False] * len(samples)
        grasps = [g for g in self.grasp_order(samples)
                  if g.index not in exclude and (turned or g.torso is None)]
        worst: tuple[int, str, SliderGrasp | None] = (-1, "", None)
        tried = 0
        dig = digests(samples, frozen, self.opt.lookahead, q_start)
        self.calls += 1

        def run(g: SliderGrasp) -> Attempt:
            return self._attempt_here(g, samples, q_start, frozen, hold_ok, dig)

        jobs = self.jobs if len(grasps) > 1 else 1
        with closing(forks.in_order(run, grasps, jobs)) as attempts:
            for a in attempts:
                tried += 1
                self._keep(a, hold_ok)
                if a.steps is not None:
                    steps = a.steps
                    clear = min(s.clearance for s in steps)
                    reused = sum(s.candidate == KEPT and not s.transition for s in steps)
                    return AssistantPlan(a.grasp, ck.free_arm(a.grasp), tuple(steps), reused,
                                         tried, clear)
                assert a.fail is not None
                if a.fail[0] > worst[0]:
                    worst = (*a.fail, a.grasp)
        at, why, g = worst
        action = samples[at].action if 0 <= at < len(samples) else -1
        grab = why.startswith(NO_HOLD) and at + 1 < len(samples)
        if grab:  # the window's first action, where the master lets go
            action = samples[at + 1].action
        raise AssistantFailed(
            f"assistant: no slider grasp keeps the cable clear; the best ({g.arm if g else '?'}"
            f", grasp {g.index if g else '?'}) failed at sample {at} (action {action}): {why}",
            at, action, why, grab)

    def grasp_order(self, samples: Sequence[Sample]) -> list[SliderGrasp]:
        """The slider grasps, the arm whose shoulder is nearer the tool on average
        first (it reaches over the tool without crossing its other arm); stable. The
        grasps that turn the torso come after the paper's, ranked among themselves by
        the shoulder at the torso's home too (``CableChecks._shoulder`` would give the
        turned one; kept as benched, docs/benchmark.md)."""
        ck = self.checks
        kin = self.w.kin
        q = self.w.home
        pts = np.array([ck.attach(s)[0] for s in samples[::10]])

        def far(g: SliderGrasp) -> float:
            shoulder = kin.frame_pose(q, kin.arms[g.arm].joints[0])[:3, 3]
            return float(np.mean(np.linalg.norm(pts - shoulder, axis=1)))

        # the grasps that turn the torso after the paper's (as slider_grasps has them)
        return sorted(self.grasps, key=lambda g: (g.torso is not None, far(g)))

    def _attempt_here(self, g: SliderGrasp, samples: Sequence[Sample], q_start, frozen,
                      hold_ok: HoldCheck | None, dig: Digests) -> Attempt:
        """Alg. 1 with slider grasp g in this process (a child of :func:`forks.in_order`
        or the planner's own), with the grasp's own random stream; its effects on the
        planner (memo, work count, hold answers) are left to :meth:`_keep`."""
        ck = self.checks
        free = ck.free_arm(g)
        touching = [frozenset({free}) if f and free else frozenset() for f in frozen]
        out = Attempt(g)
        grips = getattr(hold_ok, "grips", None)  # a hold test that keeps its answers
        known = set(grips) if grips is not None and forks.in_child() else None
        entropy, key = self._seed
        stream = ck.rng
        ck.rng = np.random.default_rng(np.random.SeedSequence(
            entropy, spawn_key=(*key, self.calls, g.index)))
        logs = (forks.captured_logs(lambda: len(out.trace)) if forks.in_child()
                else nullcontext([]))
        try:
            with logs as out.records:
                out.steps, out.fail, out.marks = self._attempt(
                    g, samples, q_start, frozen, touching, hold_ok, dig, out.trace)
        except AssistantBudgetSpent as exc:
            out.refused = exc.at
        finally:
            ck.rng = stream
        if known is not None and grips is not None:
            out.grips = {k: v for k, v in grips.items() if k not in known}
        return out

    def _keep(self, a: Attempt, hold_ok: HoldCheck | None) -> None:
        """Keep what attempt ``a`` leaves behind, as a run after the attempts kept so
        far would have: it counts against the work budget from where they left it, and
        where that is spent, the solve ends there (raises AssistantBudgetSpent)."""
        room = self.opt.max_samples - self.evaluated
        if len(a.trace) > room or a.refused is not None:
            at = a.trace[room] if len(a.trace) > room else a.refused
            assert at is not None
            forks.replay(a.records, upto=room)
            self.evaluated = self.opt.max_samples
            raise AssistantBudgetSpent(self.opt.max_samples, a.grasp.index, *at)
        self.evaluated += len(a.trace)
        if a.marks is not None:
            self.memo[a.grasp.index] = a.marks
        if a.grips:
            hold_ok.grips.update(a.grips)  # type: ignore[union-attr]
        forks.replay(a.records)

    def _attempt(self, g: SliderGrasp, samples: Sequence[Sample], q_start, frozen, touching,
                 hold_ok: HoldCheck | None, dig: Digests, trace: list[tuple[int, int]]):
        """Alg. 1 with slider grasp g, from where its last run's state still holds.

        A run resumed past the master's change that gets stuck in the first changed
        action blames the state it entered with: the grasp is run again from the
        first sample, its first pose solved from a random arm configuration (the
        master's replan alone cannot get the slider out of a dead end it entered
        earlier). Every master sample it goes through is added to ``trace``. Returns
        (steps, None, marks) or (None, (sample, why), marks): marks, the grasp's state
        for the next replan (None: the one it had)."""
        memo = self.memo.get(g.index)
        if memo is not None and memo.failed_at is not None and self._same_dead_end(
                memo, dig, samples):
            return None, (memo.failed_at, memo.why), None
        k0 = memo.resume_point(dig) if memo is not None else 0
        restarts = memo.restarts if memo is not None else 0
        marks = Marks(dig, restarts=restarts)
        steps, fail = self._run(g, samples, q_start, frozen, touching, hold_ok, marks, trace,
                                memo if k0 > 0 else None, k0)
        if steps is None and k0 > 0 and memo is not None:
            changed = min(memo.digests.first_difference(dig), len(samples) - 1)
            if samples[fail[0]].action == samples[changed].action:
                log.debug("Alg. 1 (slider grasp %d) resumed at sample %d is stuck at %d in the "
                          "first changed action: run again afresh", g.index, k0, fail[0])
                again = Marks(dig, restarts=restarts + 1)
                steps, fail2 = self._run(g, samples, q_start, frozen, touching, hold_ok, again,
                                         trace, random_start=True)
                marks = again
                fail = fail2 if steps is not None or fail2[0] >= fail[0] else fail
        return steps, fail, marks

    def _run(self, g: SliderGrasp, samples: Sequence[Sample], q_start, frozen, touching,
             hold_ok: HoldCheck | None, marks: Marks, trace: list[tuple[int, int]],
             resume: Marks | None = None, k0: int = 0, random_start: bool = False):
        """One run of Alg. 1 with slider grasp g, its state recorded in ``marks``;
        from sample k0 with the state ``resume`` recorded there, or from the first
        sample (``random_start``: its IK warm-started from a random arm configuration)."""
        ck = self.checks
        w = self.w
        n = len(self.candidates)
        idx = chain(w.kin, g).q_index
        steps: list[AssistantSample] = marks.steps
        q_prev = np.array(q_start, dtype=float, copy=True)
        if g.torso is not None:  # turned for the whole plan
            q_prev[w.kin.q_index(g.torso)] = g.turn
        if random_start:  # the arm's own joints (the torso keeps its turn)
            arm = w.kin.arms[g.arm]
            q_prev[arm.q_index] = ck.rng.uniform(arm.lower, arm.upper)
        s_prev: NDArray[np.float64] | None = None
        i_last = 0
        if resume is not None:
            n_steps, q_prev, s_prev, i_last = resume.states[k0]
            steps.extend(resume.steps[:n_steps])
            marks.states.extend(resume.states[:k0])
            marks.upto.update({m: u for m, u in resume.upto.items() if m <= k0})
        budget = [BRIDGE_BUDGET]
        resume_at = k0  # a bridge carries the run past the sample it was stuck at
        for k in range(k0, len(samples)):
            if k < resume_at:
                continue
            sample = samples[k]
            marks.states.append((len(steps), q_prev, s_prev, i_last))
            if self.evaluated + len(trace) >= self.opt.max_samples:
                raise AssistantBudgetSpent(self.opt.max_samples, g.index, sample.index,
                                           sample.action)
            trace.append((sample.index, sample.action))
            deadline.check(f"Alg. 1 (slider grasp {g.index}) at master sample {sample.index}")
            here = Here(ck, k, sample, g, q_prev, s_prev, touching[k])
            found: Check | None = None
            fallback = None
            chosen = -1
            tally: Counter = Counter()
            entering = hold_ok is not None and k + 1 < len(samples) and frozen[k + 1]
            if not frozen[k]:
                order: Iterable[int] = self.candidates.order(i_last)
                if entering:  # the slider stays through the window: more places to try
                    order = itertools.chain(order, range(n, n + len(self.hold_extras)))
                steady = self._steady(here, samples, steps) if self.keep_length else {}
                order = itertools.chain(steady, order)
                # where the look-ahead decides (not at the first sample, whose move draws
                # from the random stream, nor before a hold), once a fallback is kept, a
                # candidate whose point alone fails there can change nothing: not moved to
                ahead = (None if entering or here.s_prev is None
                         else self.moves.ahead_frame(samples, k))
                for i in order:
                    if i < 0:  # a pose off the candidates that keeps the cable's length
                        s_pt, yaw = steady[i], None
                    else:
                        cs, j = self.candidate(i)
                        s_pt = cs.point(j, here.t, here.R)
                        yaw = ck.candidate_yaw(s_pt, g, cs.rolls[j])
                    if fallback is not None and self.moves.fails_ahead(s_pt, ahead):
                        tally["fails ahead"] += 1
                        continue
                    c, trans = self.moves.move(here, s_pt, yaw, steps)
                    if c.ok and entering:
                        if not hold_ok(k, g, c.q, c.cable):  # type: ignore[misc]
                            fallback = fallback or (c, i, s_pt, trans)
                            tally["no tension hold from there"] += 1
                            continue
                    elif c.ok and not self.moves.holds_ahead(s_pt, samples, k, g, c.q, touching):
                        # valid now but not a little later: keep it only as a fallback,
                        # so the slider changes side while there is room to move
                        fallback = fallback or (c, i, s_pt, trans)
                        tally["fails ahead"] += 1
                        continue
                    if c.ok:
                        steps.extend(trans)
                        found, chosen = c, i
                        i_last = self._last(i, i_last, s_pt, here)
                        s_cur = s_pt
                        break
                    tally[c.why] += 1
                if found is None and fallback is not None and not here.kept.ok:
                    if entering:  # every candidate that passes is one the hold test refused
                        return self._stuck(marks, k, NO_HOLD + self._summary(tally))
                    c, i, s_cur, trans = fallback
                    steps.extend(trans)
                    found, chosen = c, i
                    i_last = self._last(i, i_last, s_cur, here)
            if found is None:
                if s_prev is None:
                    return self._stuck(marks, k, self._summary(tally))
                c = ck.no_jump(here.kept, steps)
                if not c.ok:
                    bridged = (None if frozen[k] else
                               self._bridge(g, samples, k, marks, frozen, touching, budget))
                    if bridged is not None:
                        q_prev, s_prev, i_last, e = bridged
                        resume_at = e + 1
                        continue
                    why = c.why
                    if why == "collision":
                        # the pose kept: the master at this sample, the slider arm as before
                        q_kept = sample.q.copy()
                        q_kept[idx] = q_prev[idx]
                        why = ck.why_collision(q_kept, sample, g, ck.cable_shape(
                            here.t, s_prev, ck.source(q_kept)).points, touching[k])
                    reason = ("cable held, the slider cannot move: " if frozen[k] else
                              "no candidate and the previous pose is not reusable: ")
                    return self._stuck(marks, k, reason + (self._summary(tally) + "; reuse: "
                                                           if tally else "") + why)
                if entering and not frozen[k] and not hold_ok(k, g, c.q, c.cable):  # type: ignore[misc]
                    return self._stuck(marks, k, NO_HOLD + (self._summary(tally) + "; reuse: "
                                                            if tally else "")
                                       + "no tension hold from there")
                found, s_cur = c, s_prev
            q_prev = found.q
            steps.append(self.moves.step(here, found, s_cur, chosen))
            s_prev = s_cur
        return steps, None

    def _steady(self, here: Here, samples: Sequence[Sample],
                steps: Sequence[AssistantSample]) -> dict[int, NDArray[np.float64]]:
        """Slider points off the candidates for a gadget that winds on command (its
        motor's time is the cable's length change), by their candidate label, in the
        order to try them: the last slider point carried with the tool's attach frame
        (as a candidate moves) and turned on its sphere about the attach point, towards
        the source or away from it, until the cable is as long as at the last step, by
        at most 90 % of ``step`` from the last point (no transition) (:data:`STEADY`);
        the carried point without the turn (:data:`CARRIED`). The turned point only
        where it differs; none at the first sample."""
        if here.s_prev is None:  # the first sample (later ones follow a step)
            return {}
        ck = self.checks
        t_prev, R_prev = ck.attach(samples[here.k - 1])
        rel = here.s_prev - t_prev
        base = here.t + here.R @ (R_prev.T @ rel)
        radius = float(np.linalg.norm(rel))
        carried = {CARRIED: base}
        # the assistant as check() sees it before the IK: the slider arm of the last step
        h = ck.source(ck.q_from(steps[-1], here.sample, here.g))

        def length(s_pt) -> float:
            return ck.cable_shape(here.t, s_pt, h).length

        target = CableShape(steps[-1].cable).length
        reach = self.opt.step * 0.9 - float(np.linalg.norm(base - here.s_prev))
        l0 = length(base)
        if reach <= 1e-4 or abs(l0 - target) < 1e-4:
            return carried
        n = (base - here.t) / radius
        d = h - (base + np.array([0.0, 0.0, ck.b]))  # the cable leaves the slider's top
        e = d - (d @ n) * n  # on the sphere, the way the slider -> source part shortens
        e_norm = float(np.linalg.norm(e))
        if e_norm < 1e-9:
            return carried
        e /= e_norm
        if l0 < target:
            e = -e  # away from the source: a longer cable
        phi_max = reach / radius

        def at(phi: float):
            return here.t + radius * (math.cos(phi) * n + math.sin(phi) * e)

        # the turn is at most a few degrees, well short of the point nearest the source:
        # the length changes one way along it, and bisection finds where it meets target
        lo, hi = 0.0, phi_max
        if (length(at(hi)) - target) * (l0 - target) > 0:
            return {STEADY: at(hi), **carried}  # the whole turn allowed still falls short
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            if (length(at(mid)) - target) * (l0 - target) > 0:
                lo = mid
            else:
                hi = mid
        return {STEADY: at(hi), **carried}

    def _last(self, i: int, i_last: int, s_pt, here: Here) -> int:
        """Alg. 1's i_last after candidate ``i`` was taken at ``s_pt``: i itself; the
        last one after a hold extra; the candidate nearest the slider after a pose off
        the candidates (the next sample tries the candidates nearest the slider first)."""
        if i < 0:
            return self.candidates.nearest(s_pt, here.t, here.R)
        return i if i < len(self.candidates) else i_last

    def _bridge(self, g: SliderGrasp, samples: Sequence[Sample], k: int, marks: Marks,
                frozen, touching, budget: list[int]):
        """Alg. 1 is stuck at sample k: no candidate passes and the kept pose does not.
        Go back b samples (:data:`BRIDGE_BACK`) to j = k - b and try there each
        candidate i (in Alg. 1's order, moved to as Alg. 1 moves) that the slider can
        then follow, candidate i at every sample up to e = k + :data:`BRIDGE_AHEAD`
        (kept where it was when i fails). The first that reaches e replaces the
        run's steps and states from j on; the states it chose record that they depend
        on what made sample k a dead end. Not across a tension hold, nor from the
        first sample; at most ``budget[0]`` candidates (with IK) per run, counted down.

        Returns: the loop state after e (assistant configuration, slider point, last
        candidate, e), or None (nothing reaches e)."""
        ck = self.checks
        n = len(samples)
        e = min(k + BRIDGE_AHEAD, n - 1)
        upto = marks.digests.depends[e + 1] if e + 1 < n else n - 1
        for b in BRIDGE_BACK:
            j = k - b
            if j < 1 or any(frozen[j:min(e + 2, n)]):
                return None  # the first sample, or the slider held in between
            n_steps, q0, s0, i0 = marks.states[j]
            if s0 is None:
                return None
            prior = marks.steps[:n_steps]
            heres = [Here(ck, m, samples[m], g, q0, s0, touching[m]) for m in range(j, e + 1)]
            for i in self.candidates.order(i0):
                if budget[0] <= 0:
                    return None
                deadline.check(f"Alg. 1 (slider grasp {g.index}) bridging to master sample "
                               f"{samples[k].index}")
                if not all(ck.check(self.candidates.point(i, h.t, h.R), h.sample, g, q0,
                                    coarse=True).ok for h in (heres[k - j], heres[0])):
                    continue  # the geometry alone (distance, bends) fails at j or k
                budget[0] -= 1
                path = self._follow(i, i0, heres, prior)
                if path is None:
                    continue
                log.debug("Alg. 1 (slider grasp %d) stuck at sample %d: bridged from sample "
                          "%d with candidate %d", g.index, k, j, i)
                del marks.steps[n_steps:]
                del marks.states[j:]
                for m in [m for m in marks.upto if m >= j]:
                    del marks.upto[m]
                for m, (state, new) in enumerate(path, start=j):
                    marks.states.append((len(marks.steps), *state))
                    if m > j:  # the state before j is the run's own
                        marks.upto[m] = upto
                    marks.steps.extend(new)
                last = marks.steps[-1]
                return ck.q_from(last, samples[e], g), last.slider.copy(), i, e
        return None

    def _follow(self, i: int, i_last: int, heres: list[Here],
                prior: list[AssistantSample]):
        """The slider moved to candidate i at the first sample of ``heres`` (entered
        with the last candidate ``i_last``), then following it (or kept where it was
        when it fails) through the last. Returns, per sample, the loop state before
        it (configuration, slider point, last candidate) and its steps; None when a
        sample fails."""
        ck = self.checks
        cs = self.candidates
        out = []
        steps = list(prior)
        q, s = heres[0].q_prev, heres[0].s_prev
        for m, h0 in enumerate(heres):
            h = h0 if m == 0 else Here(ck, h0.k, h0.sample, h0.g, q, s, h0.touching)
            s_pt = cs.point(i, h.t, h.R)
            c, trans = self.moves.move(h, s_pt, ck.candidate_yaw(s_pt, h.g, cs.rolls[i]), steps)
            chosen = i
            if not c.ok and m > 0:
                c, trans, s_pt, chosen = ck.no_jump(h.kept, steps), [], s, -1
            if not c.ok:
                return None
            new = [*trans, self.moves.step(h, c, s_pt, chosen)]
            out.append(((q, s, i_last if m == 0 else i), new))
            steps.extend(new)
            q, s = c.q, s_pt
        return out

    def _stuck(self, marks: Marks, k: int, why: str):
        """Record the dead end at sample k and the last sample it depends on: the
        samples Alg. 1 looked at there (look-ahead, the hold window after k) and
        those its bridges followed (through k + :data:`BRIDGE_AHEAD`)."""
        dep = marks.digests.depends
        n = len(dep)
        marks.failed_at, marks.why = k, why
        marks.fail_upto = max(dep[k], dep[min(k + 1, n - 1)],
                              min(k + BRIDGE_AHEAD + 1, n - 1),  # a bridge reads frozen[e + 1]
                              max((u for m, u in marks.upto.items() if m <= k), default=-1))
        return None, (k, why)

    @staticmethod
    def _same_dead_end(memo: Marks, dig: Digests, samples: Sequence[Sample]) -> bool:
        """The grasp's last run got stuck at a sample whose inputs this run shares: the
        samples through ``memo.fail_upto`` are unchanged, so the run would enter the
        dead end in the same state and see the same candidates there, and its bridges
        the same samples (a run resumed there would have a new bridge budget: the
        bridges of a run that had spent its own before the dead end are not tried
        again either). Not when the dead end lies in the first changed action (that
        case is run again afresh: :meth:`_attempt`)."""
        if memo.digests == dig:
            return True
        changed = memo.digests.first_difference(dig)
        if memo.fail_upto >= changed:
            return False
        assert memo.failed_at is not None
        return changed >= len(samples) or (samples[memo.failed_at].action
                                           != samples[changed].action)

    @staticmethod
    def _summary(tally: Counter) -> str:
        return ", ".join(f"{k}: {v}" for k, v in tally.most_common()) or "no candidate"

