"""Slider transitions while the master moves.

Where Alg. 1 finds no slider pose near the last one, it moves the slider to a
far candidate in small IK steps with the master standing at that sample (a
transition): the master has to stop there. Here the slider arm's joint path
through a transition (from where it is a few samples earlier, through Alg. 1's
transition steps, to the new pose) is spread over the master's samples just
before it, about ``BLEND_STEP`` of the slider arm per sample, so the slider
starts its move earlier and the master does not stop. The in-between
configurations are points on that joint path (interpolated between Alg. 1's
IK-solved steps, which are at most 0.25 rad apart), paired with other tool poses.

Each pairing must pass what Alg. 1 asks of a reused pose at that sample
(slider height, tool-slider distance ω ± tolerance, bends, the gadget's shape
check, collisions of everything incl. both cable segments), the slider arm's
sweep from the previous step (every ``AMSOptions.sweep_step`` rad), and keep
the slider within ``UPRIGHT`` of vertical, and, with a gadget that winds the
cable on command, change the cable's length by at most ``WINDING_SLACK`` per step
(commands are made at the steps, not within them). Samples the slider must keep (inside
a tension hold, the sample before one, the first sample, samples changed for
an earlier transition) are never used.

A transition with no samples before it to move along (the commonest: the first
sample after a tension hold, where the slider had to stay) is made over the
samples after it instead (:func:`_after`): the slider stays where it was as the
master arrives, then follows its joint path (through Alg. 1's transition steps
and on through Alg. 1's own steps after it) about ``BLEND_STEP`` per sample,
until it meets Alg. 1's pose a few samples on; each step is checked as above.
A transition that can be spread neither way stays as it was, and the plan says
why the master waits there.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from tamp_tether.cable.checks import CableChecks
from tamp_tether.cable.slider import AssistantPlan, AssistantSample, chain
from tamp_tether.geometry import along_joint_path, joint_arclength
from tamp_tether.task.trajectory import Sample

#: Largest joint change [rad] of the slider arm per master sample in a handed-over
#: transition (about the master's own step, so neither arm waits for the other).
BLEND_STEP = 0.03
#: A transition this close to the plan's start (in master samples, no hold before it)
#: may become the slider's first pose even where earlier transitions took the
#: samples before it (they go with it when that pose passes from the start on).
START_SAMPLES = 200
#: The slider stays this upright at the in-between configurations (cosine of the
#: tilt of the hand's x axis from the vertical).
UPRIGHT = 0.999


def blend_transitions(checks: CableChecks, plan: AssistantPlan, samples: Sequence[Sample],
                      held: Sequence[bool]) -> AssistantPlan:
    """The plan with as many transitions as possible spread over the samples before
    them (``held``: per sample, the cable is held there, so the slider stays). A
    transition whose samples before it are taken by an earlier one is spread together
    with it: the slider's path from before the earlier one's samples through both
    (Alg. 1's own steps in between) over all the samples up to the later one."""
    steps_at = plan.by_sample()
    original = plan.by_sample()
    n = len(samples)
    keep = [bool(held[k]) or (k + 1 < n and bool(held[k + 1])) or k == 0 for k in range(n)]
    busy_until = 0  # samples before this one were changed or are a transition
    chain_from = 0  # the sample the last transition's samples to move along came after
    for k in range(n):
        steps = steps_at[k]
        if not any(st.transition for st in steps):
            continue
        w = _window(keep, k, busy_until)
        new, why = _hand_over(checks, plan, samples, steps_at, held, k, w)
        if new is None and w.cut_by_earlier and not any(keep[chain_from + 1:k]):
            # the earlier transition and this one as one move over all their samples
            path = np.vstack([steps_at[chain_from][-1].q_arm,
                              *(st.q_arm for j in range(chain_from + 1, k + 1)
                                for st in original[j])])
            merged, why_not = _moved_along(checks, plan, samples, steps_at, held,
                                           chain_from + 1, k, path)
            if merged is not None:  # it covers every sample from chain_from + 1 to k - 1
                new = merged
            else:
                why = f"{why}; with it, over {k - chain_from - 1} samples: {why_not}"
        else:
            chain_from = w.start - 1
        if new is None and (w.start <= 1 or k <= START_SAMPLES) and not any(held[:k + 1]):
            # near the plan's start (no hold before it, the samples before it free or
            # taken by earlier transitions only): the slider may start where this
            # transition ends, if that pose passes from the start on
            new = _start_there(checks, plan, samples, k)
        if new is not None:
            for st in new:
                steps_at[st.sample] = [st]
            steps_at[k] = [steps[-1]]
            busy_until = k + 1
            continue
        after, why_after = _after(checks, plan, samples, steps_at, held, keep, k)
        if after is not None:  # the slider stays at k and catches up while the master goes on
            for st in after:
                steps_at[st.sample] = [st]
            busy_until = after[-1].sample + 1
            continue
        # the master waits here: say why
        why = f"{why}; after it: {why_after}"
        steps_at[k] = [replace(steps[0], wait_why=why), *steps[1:]]
        busy_until = k + 1
    out = tuple(st for k in range(n) for st in steps_at[k])
    return replace(plan, steps=out, min_clearance=min(st.clearance for st in out))


@dataclass(frozen=True)
class _Window:
    """The samples ``start .. k - 1`` before a transition at k that the slider may move
    along (none kept, none taken by an earlier transition); ``cut_by_earlier``: an
    earlier transition's samples end it, not a hold or the plan's start."""

    start: int
    cut_by_earlier: bool
    why_short: str


def _window(keep, k: int, busy_until: int) -> _Window:
    lo_limit = max(busy_until, 1)
    avail = 0
    while k - avail - 1 >= lo_limit and not keep[k - avail - 1]:
        avail += 1
    before = k - avail - 1
    cut = before >= 1 and before < busy_until and not keep[before]
    if before < 1:
        what = "the plan's start"
    elif cut or before < busy_until:
        what = "an earlier transition"
    else:
        what = "a tension hold"
    return _Window(k - avail, cut, f"{avail} master samples before it to move along "
                                   f"({what} before them)")


def _hand_over(checks: CableChecks, plan: AssistantPlan, samples, steps_at, held, k: int,
               w: _Window) -> tuple[list[AssistantSample] | None, str]:
    """Slider steps for the samples of window ``w`` before k that do the transition at k
    while the master moves, or None and why no such spread passes the checks."""
    avail = k - w.start
    if avail < 2:
        return None, w.why_short
    prev = steps_at[w.start - 1][-1].q_arm
    path = np.vstack([prev, *(st.q_arm for st in steps_at[k])])  # to the final pose
    need = int(np.ceil(joint_arclength(path)[-1] / BLEND_STEP))
    m = min(avail, max(need - 1, 1))
    lo = k - m
    # the slider leaves from where it is at lo - 1 (not where it was before the window)
    path[0] = steps_at[lo - 1][-1].q_arm
    return _moved_along(checks, plan, samples, steps_at, held, lo, k, path)


def _moved_along(checks: CableChecks, plan: AssistantPlan, samples, steps_at, held, lo: int,
                 k: int, path) -> tuple[list[AssistantSample] | None, str]:
    """The slider's move from its pose at lo - 1 to its final pose at k made over the
    samples lo .. k - 1: along its joint ``path`` (:func:`_spread`), else with the tool
    (:func:`_follow`); or None and why neither passes."""
    out, why = _spread(checks, plan, samples, steps_at, held, lo, k, path)
    if out is not None:
        return out, why
    out, why_follow = _follow(checks, plan, samples, steps_at, held, lo, k)
    if out is not None:
        return out, why_follow
    return None, f"{why}; {why_follow}"


def _after(checks: CableChecks, plan: AssistantPlan, samples, steps_at, held, keep, k: int
           ) -> tuple[list[AssistantSample] | None, str]:
    """The transition at k made over the samples after it: the slider kept at k where
    it was before (as the master arrives there), then moving along its joint path
    through Alg. 1's transition steps and its own steps after k, about
    ``BLEND_STEP`` per sample, so that it meets Alg. 1's pose at a later sample e
    (``_moved_along`` over k + 1 .. e - 1); the steps from k to e - 1, or None and why
    not. Only over samples that are free (no hold, not the sample before one, no
    transition of their own); twice as many samples when the first spread fails."""
    n = len(samples)
    steps = steps_at[k]
    if k < 1 or k + 2 >= n:
        return None, "no master samples after it"
    g = plan.grasp
    before = steps_at[k - 1][-1]
    touching = frozenset({plan.free_arm}) if held[k] and plan.free_arm else frozenset()
    s = samples[k]
    # what Alg. 1 asked of the master's arrival there (isReusable, the cable's length)
    kept = checks.no_jump(checks.kept(before.slider, s, g,
                                      checks.q_from(before, samples[k - 1], g), touching),
                          [before])
    if not kept.ok:
        return None, f"the slider kept at sample {k}: {kept.why}"
    stay = AssistantSample(k, False, before.q_arm, before.slider, kept.cable, -1,
                           checks.clearance_of(kept, s, g, touching))
    last = k
    while last + 1 < n and not keep[last + 1] and not any(st.transition
                                                          for st in steps_at[last + 1]):
        last += 1
    if last - k < 2:
        return None, f"{last - k} free master samples after it"
    path = [before.q_arm, *(st.q_arm for st in steps)]
    own = np.vstack([path, *(steps_at[j][-1].q_arm for j in range(k + 1, last + 1))])
    length = joint_arclength(own)
    e = next((j for j in range(k + 2, last + 1)
              if length[len(path) - 1 + j - k] <= BLEND_STEP * (j - k)), last)
    why = ""
    for end in dict.fromkeys((e, min(k + 2 * (e - k), last))):
        at = dict(steps_at)
        at[k] = [stay]
        out, why = _moved_along(checks, plan, samples, at, held, k + 1, end,
                                own[:len(path) + end - k])
        if out is not None:
            return [stay, *out], ""
    return None, why


def _follow(checks: CableChecks, plan: AssistantPlan, samples, steps_at, held, lo: int, k: int
            ) -> tuple[list[AssistantSample] | None, str]:
    """The slider from its pose at lo - 1 to its final pose at k moved with the tool:
    at each sample between, its offset from the cable exit turned (slerp) and
    stretched from the one to the other, the hand's turn about the vertical in between,
    the arm by IK from the step before (no restarts: no random numbers); each step
    checked as a reused pose with the sweep from the step before; or None and why
    not."""
    g = plan.grasp
    arm = chain(checks.w.kin, g)
    a, b = steps_at[lo - 1][-1], steps_at[k][-1]
    oa = a.slider - checks.attach(samples[lo - 1])[0]
    ob = b.slider - checks.attach(samples[k])[0]
    la, lb = float(np.linalg.norm(oa)), float(np.linalg.norm(ob))
    da, db = oa / la, ob / lb
    ang = float(np.arccos(np.clip(da @ db, -1.0, 1.0)))
    q_prev = checks.q_from(a, samples[lo - 1], g)
    q_to = checks.q_from(b, samples[k], g)
    ya = checks.hand_yaw(q_prev, g)
    dy = (checks.hand_yaw(q_to, g) - ya + np.pi) % (2 * np.pi) - np.pi
    free = plan.free_arm
    cable_prev = a.cable
    out: list[AssistantSample] = []
    m = k - lo
    for j in range(m):
        i = lo + j
        f = (j + 1) / (m + 1)
        d = da if ang < 1e-9 else (np.sin((1 - f) * ang) * da + np.sin(f * ang) * db) / np.sin(ang)
        s = samples[i]
        s_pt = checks.attach(s)[0] + d * ((1 - f) * la + f * lb)
        touching = frozenset({free}) if held[i] and free else frozenset()
        try:
            c = checks.check(s_pt, s, g, q_prev, touching=touching, margin=False,
                             yaw=float(ya + f * dy))
        except RuntimeError:  # the IK's step is not a number from this warm start
            return None, f"moving with the tool, at sample {i}: no IK for the slider hand"
        if not c.ok:
            return None, f"moving with the tool, at sample {i}: {c.why}"
        if checks.cable_jump(cable_prev, c.cable):
            return None, f"moving with the tool, the wound cable's length would jump at {i}"
        out.append(AssistantSample(i, False, c.q[arm.q_index].copy(), s_pt, c.cable, -1,
                                   checks.clearance_of(c, s, g, touching)))
        q_prev, cable_prev = c.q, c.cable
    why = _last_step(checks, plan, samples[k], b, q_prev, cable_prev)
    return (None, f"moving with the tool, {why}") if why else (out, "")


def _start_there(checks: CableChecks, plan: AssistantPlan, samples, k: int
                 ) -> list[AssistantSample] | None:
    """The slider at the final pose of the transition at k from the plan's start on
    (samples 0 .. k - 1), each re-checked as a kept pose with the master's move to it;
    None when one fails. The plan begins with the slider at its first pose, wherever
    that is (the assistant gets there before the plan starts)."""
    g = plan.grasp
    arm = chain(checks.w.kin, g)
    final = next(st for st in plan.steps if st.sample == k and not st.transition)
    out: list[AssistantSample] = []
    q_prev = None
    for i in range(k + 1):
        s = samples[i]
        q = checks.q_from(final, s, g)
        if i < k:
            c = checks.check(final.slider, s, g, q, q_arm=final.q_arm, first=i == 0,
                             margin=False)
            if not c.ok:
                return None
        else:
            c = None
        if q_prev is not None and checks.sweep_collides(
                q_prev, q, arm, checks.scene(s, g, c.cable if c else final.cable)):
            return None
        if c is not None:
            out.append(AssistantSample(i, False, final.q_arm, final.slider, c.cable, -1,
                                       checks.clearance_of(c, s, g, frozenset())))
        q_prev = q
    return out


def _spread(checks: CableChecks, plan: AssistantPlan, samples, steps_at, held, lo: int, k: int,
            path) -> tuple[list[AssistantSample] | None, str]:
    """The slider's joint ``path`` (from its pose at lo - 1 to its final pose at k)
    spread over the samples lo .. k - 1, each re-checked; or None and why not."""
    g = plan.grasp
    kin = checks.w.kin
    arm = chain(kin, g)
    m = k - lo
    q_prev = samples[lo - 1].q.copy()
    q_prev[arm.q_index] = steps_at[lo - 1][-1].q_arm
    free = plan.free_arm
    out: list[AssistantSample] = []
    cable_prev = steps_at[lo - 1][-1].cable
    rows = along_joint_path(path, np.arange(1, m + 1) / (m + 1))
    for j, q_arm in enumerate(rows):
        i = lo + j
        s = samples[i]
        q = s.q.copy()
        q[arm.q_index] = q_arm
        if abs(kin.tcp_pose(q, g.arm)[2, 0]) < UPRIGHT:
            return None, f"moving along, the slider would tilt at sample {i}"
        s_pt = checks.slider_point(q, g)
        touching = frozenset({free}) if held[i] and free else frozenset()
        c = checks.check(s_pt, s, g, q_prev, q_arm=q_arm, touching=touching, margin=False)
        if not c.ok:
            why = c.why
            if why == "collision":  # name the pair
                pts = checks.cable_shape(checks.attach(s)[0], s_pt, checks.source(q)).points
                why = checks.why_collision(q, s, g, pts, touching)
            return None, f"moving along, at sample {i}: {why}"
        if checks.sweep_collides(q_prev, c.q, arm, checks.scene(s, g, c.cable, touching)):
            return None, f"moving along, the slider arm's sweep to sample {i} collides"
        if checks.cable_jump(cable_prev, c.cable):  # a motor command would be needed mid-step
            return None, f"moving along, the wound cable's length would jump at sample {i}"
        cable_prev = c.cable
        out.append(AssistantSample(i, False, q_arm, s_pt, c.cable, -1,
                                   checks.clearance_of(c, s, g, touching)))
        q_prev = c.q
    why = _last_step(checks, plan, samples[k], steps_at[k][-1], q_prev, cable_prev)
    return (None, f"moving along, {why}") if why else (out, "")


def _last_step(checks: CableChecks, plan: AssistantPlan, sample: Sample,
               final: AssistantSample, q_prev, cable_prev) -> str:
    """Why the slider arm's step from ``q_prev`` (the cable then ``cable_prev``) to its
    ``final`` pose at ``sample`` fails: a joint jump, a sweep into something, a wound
    cable's length jump; ``""`` when it passes."""
    g = plan.grasp
    arm = chain(checks.w.kin, g)
    q_to = checks.q_from(final, sample, g)
    if np.max(np.abs(final.q_arm - q_prev[arm.q_index])) > checks.opt.max_joint_step:
        return f"the slider arm would jump to its pose at sample {sample.index}"
    if checks.sweep_collides(q_prev, q_to, arm, checks.scene(sample, g, final.cable)):
        return f"the slider arm's sweep to sample {sample.index} collides"
    if checks.cable_jump(cable_prev, final.cable):
        return f"the wound cable's length would jump at sample {sample.index}"
    return ""
