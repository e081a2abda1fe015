"""How the slider gets from one step of Alg. 1 to the next: what the loop of Alg. 1
(:mod:`tamp_tether.cable.ams`) and its bridges ask of a slider pose beyond
:meth:`tamp_tether.cable.checks.CableChecks.check`: the move to it from the step
before (one step when near, else a transition while the master waits), the same
pose still valid ``lookahead`` samples on, and the step it makes.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from tamp_tether.cable.checks import CableChecks, Check
from tamp_tether.cable.slider import AssistantSample, SliderGrasp, chain
from tamp_tether.geometry import norm
from tamp_tether.task.trajectory import Sample

#: AssistantSample.candidate of a step whose pose was kept from the step before
KEPT = -1
#: AssistantSample.candidate of a step off the candidates
#: (:meth:`tamp_tether.cable.ams.AMSPlanner._steady`): the slider carried with the tool
#: and turned to keep the cable's length
STEADY = -2
#: the same, carried without the turn
CARRIED = -3

#: Largest turn of the slider hand about the vertical between two steps of a slider
#: move [rad] (a candidate with a roll farther than this from the hand is moved to).
YAW_STEP = 0.12

#: hold_ok(sample index, slider grasp, configuration, cable polyline) -> bool
HoldCheck = Callable[[int, "SliderGrasp", NDArray[np.float64], NDArray[np.float64]], bool]


class Here:
    """Alg. 1 at master sample ``k`` with the slider grasp ``g``, entered with the
    assistant at ``q_prev`` and the slider at ``s_prev`` (None: the first sample):
    the attach frame and, computed at most once, the entering pose kept here
    (isReusable) and the slider hand's turn."""

    def __init__(self, checks: CableChecks, k: int, sample: Sample, g: SliderGrasp,
                 q_prev: NDArray[np.float64], s_prev: NDArray[np.float64] | None,
                 touching: frozenset[str]) -> None:
        self.checks, self.k, self.sample, self.g = checks, k, sample, g
        self.q_prev, self.s_prev, self.touching = q_prev, s_prev, touching
        self.t, self.R = checks.attach(sample)

    @functools.cached_property
    def kept(self) -> Check:
        return self.checks.kept(self.s_prev, self.sample, self.g, self.q_prev, self.touching)

    @functools.cached_property
    def yaw_prev(self) -> float:
        return self.checks.hand_yaw(self.q_prev, self.g)


class SliderMoves:
    """The slider's moves between steps, checked with ``checks``."""

    def __init__(self, checks: CableChecks) -> None:
        self.checks = checks
        self.w = checks.w
        self.opt = checks.opt

    def step(self, here: Here, c: Check, s_pt, chosen: int) -> AssistantSample:
        """The slider step at the sample of ``here`` for a passed check (candidate
        ``chosen``, -1: kept)."""
        idx = chain(self.w.kin, here.g).q_index
        return AssistantSample(here.k, False, c.q[idx].copy(), s_pt.copy(), c.cable, chosen,
                               self.checks.clearance_of(c, here.sample, here.g, here.touching))

    def move(self, here: Here, s_pt, yaw: float | None,
             steps: Sequence[AssistantSample]) -> tuple[Check, list[AssistantSample]]:
        """checkConstraints for the slider at ``s_pt`` (the hand turned to ``yaw``, None:
        free) at the sample of ``here``, with the move there: one step when near, else
        the master arrives with the slider where it was and waits while the slider
        moves there in IK steps (the transition, returned). Fails (``why``: the
        reason) when any of it breaks a constraint or the cable's length jumps."""
        ck = self.checks
        s_prev, g = here.s_prev, here.g
        far = s_prev is not None and norm(s_pt - s_prev) > self.opt.step
        if yaw is not None and s_prev is not None and not far:
            far = abs(_wrap(yaw - here.yaw_prev)) > YAW_STEP  # the hand turns there
        # the candidate itself first (cheap); for a far one, the joint jump is left to
        # the transition below
        c = ck.check(s_pt, here.sample, g, here.q_prev, touching=here.touching,
                     first=s_prev is None, jump=not far, yaw=yaw)
        trans: list[AssistantSample] = []
        cable_prev = steps[-1].cable if steps else None
        if c.ok and far:
            arrive = ck.no_jump(here.kept, steps)
            if not arrive.ok:
                return Check(False, f"master arrives with the slider kept: {arrive.why}"), []
            tr = self.transition(s_prev, s_pt, here.sample, g, here.q_prev, here.touching,
                                  cable_prev, yaw)
            if tr is None:
                return Check(False, "slider move between samples"), []
            trans = tr
            if trans:  # the state the transition starts from, as the master arrives
                trans[0] = replace(trans[0], cable_before=arrive.cable)
                c = ck.check(s_pt, here.sample, g, ck.q_from(trans[-1], here.sample, g),
                             touching=here.touching, yaw=yaw)
        last = trans[-1].cable if trans else cable_prev
        if c.ok and last is not None and ck.cable_jump(last, c.cable):
            return Check(False, "cable length jump (winding)"), []
        return c, trans

    def transition(self, s0, s1, sample: Sample, g: SliderGrasp, q_prev, touching,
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
        ra, rb = norm(a), norm(b)
        ua, ub = a / ra, b / rb
        ang = math.acos(max(-1.0, min(1.0, float(ua @ ub))))
        length = max(ang * max(ra, rb), abs(rb - ra), norm(s1 - s0))
        y0 = dy = 0.0
        if yaw is not None:
            y0 = ck.hand_yaw(q_prev, g)
            dy = _wrap(yaw - y0)
        n_steps = math.ceil(max(length / self.opt.step, abs(dy) / YAW_STEP))
        out = []
        q = q_prev
        idx = chain(self.w.kin, g).q_index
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

    def _ahead(self, samples, k) -> int | None:
        """The sample :meth:`holds_ahead` checks from sample k (None: it checks none)."""
        if self.opt.lookahead <= 0:
            return None
        j = min(k + self.opt.lookahead, len(samples) - 1)
        return None if j == k else j

    def holds_ahead(self, s_pt, samples, k, g, q, touching) -> bool:
        """The slider kept at s_pt (assistant at q) still passes ``lookahead`` samples on."""
        j = self._ahead(samples, k)
        if j is None:
            return True
        qa = q[chain(self.w.kin, g).q_index]
        return self.checks.check(s_pt, samples[j], g, q, q_arm=qa, touching=touching[j]).ok

    def ahead_frame(self, samples, k) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """The tool's attach point and frame at the sample :meth:`holds_ahead` checks
        from sample k (None: it checks none), for :meth:`fails_ahead`."""
        j = self._ahead(samples, k)
        return None if j is None else self.checks.attach(samples[j])

    def fails_ahead(self, s_pt, frame) -> bool:
        """:meth:`holds_ahead` is False for the slider at s_pt, whatever the assistant's
        configuration: s_pt fails the tests of the sample it checks that ask nothing of
        the assistant (:meth:`CableChecks.pose_fault`; ``frame``: :meth:`ahead_frame`)."""
        return frame is not None and bool(self.checks.pose_fault(s_pt, *frame))


def _wrap(a: float) -> float:
    """An angle in (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))
