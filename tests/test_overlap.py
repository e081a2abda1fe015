"""The assistant moving while the master does: tied free-hand moves and handed-over
slider transitions are checked, not assumed."""

import itertools

import numpy as np
import pytest

from tamp_tether.cable.ams import AMSPlanner
from tamp_tether.cable.checks import CableChecks
from tamp_tether.cable.lockstep import _Tie
from tamp_tether.gadgets.registry import load_gadget
from tamp_tether.geometry import along_joint_path
from tamp_tether.solver import assistant_samples


@pytest.mark.tasks("i")
def test_a_tied_move_through_a_collision_is_refused(solutions):
    sol = solutions["i"]
    h = next(h for h in sol.holds if h.lead)
    w, sc, task = sol.world, sol.scenario, sol.task
    gadget = load_gadget(sc.gadget.type, dict(sc.gadget.params), sc.source)
    ams = AMSPlanner(CableChecks(w, gadget, np.random.default_rng(0)))
    samples = assistant_samples(w, task)
    tie = _Tie(ams.checks, sol.assistant, samples)
    rows = h.hold.segments[0].path
    assert tie._free(h.lead, rows)  # what the planner tied passes the check again
    # the same move with the free hand swung, half way, into a colliding configuration
    arm = w.kin.arms[sol.assistant.free_arm]
    k = len(h.lead) // 2
    mid = h.lead[k]
    rng = np.random.default_rng(1)
    for _ in range(2000):
        q_bad = rng.uniform(arm.lower, arm.upper)
        q = samples[mid].q.copy()
        q[arm.q_index] = q_bad
        if w.collision.in_collision(q):
            break
    else:
        raise AssertionError("no colliding configuration of the free arm found")
    detour = along_joint_path(np.vstack([rows[0], q_bad, rows[-1]]), np.linspace(0, 1, len(h.lead)))
    detour[k] = q_bad  # the bad configuration itself is a row, at that sample
    assert not tie._free(h.lead, detour)


def _alone(sol, plan):
    """The master and the slider timed alone (no holds), through ``plan``."""
    from dataclasses import replace

    from tamp_tether.timing.schedule import time_plan

    return time_plan(replace(sol, assistant=plan, holds=(), actions=sol.task.actions))


def _slider_path(plan) -> float:
    """Length of the slider arm's joint path over the plan's steps [rad]: the largest
    joint change of each step, summed."""
    q = np.array([st.q_arm for st in plan.steps])
    return float(np.sum(np.max(np.abs(np.diff(q, axis=0)), axis=1)))


@pytest.mark.tasks("iii")
def test_transitions_handed_to_earlier_samples_shorten_the_plan(raw_iii):
    """On one master plan: Alg. 1's slider plan, and the same with its transitions
    spread over the samples before them. The blended one has fewer transition steps,
    the master stops less often and the plan (master and slider) is shorter; every
    blended step is re-checked like the planner's own (tests/test_four_arm.py)."""
    from tamp_tether.cable.blend import blend_transitions

    sol, checks, samples, held, raw = raw_iii
    blended = blend_transitions(checks, raw, samples, held)
    n_trans = [sum(st.transition for st in p.steps) for p in (raw, blended)]
    assert n_trans[1] < n_trans[0]
    # the master and the slider alone (no holds): the same master plan in both
    t_raw, t_blend = (_alone(sol, p) for p in (raw, blended))
    assert t_blend.moves < t_raw.moves and t_blend.duration < t_raw.duration


@pytest.mark.tasks("iii")
def test_the_smoothed_slider_path_is_shorter_and_passes_every_check(raw_iii):
    """The slider arm's path shortcut between its anchors: a shorter joint path, a
    shorter plan; the anchors (the first and last samples, the tension holds and the
    sample before each, the transitions and the sample before each) keep Alg. 1's
    steps; every changed step passes the checks of a reused pose again, with the
    arm's sweep from the step before it."""
    from tamp_tether.cable.blend import blend_transitions
    from tamp_tether.cable.smooth import UPRIGHT, smooth_slider

    sol, checks, samples, held, raw = raw_iii
    blended = blend_transitions(checks, raw, samples, held)
    smooth = smooth_slider(checks, blended, samples, held)
    assert len(smooth.steps) == len(blended.steps)
    changed = [(a, b) for a, b in zip(blended.steps, smooth.steps, strict=True) if a is not b]
    assert len(changed) > len(smooth.steps) // 4
    assert _slider_path(smooth) < 0.6 * _slider_path(blended)
    assert _alone(sol, smooth).duration < 0.8 * _alone(sol, blended).duration
    n = len(samples)
    trans = {st.sample for st in blended.steps if st.transition}
    anchors = {0, n - 1} | {k for k in range(n) if held[k] or (k + 1 < n and held[k + 1])} \
        | trans | {k - 1 for k in trans}
    g = smooth.grasp
    arm = checks.w.kin.arms[g.arm]
    by = smooth.by_sample()
    for old, new in changed:
        assert new.sample not in anchors and not new.transition and not old.transition
        s = samples[new.sample]
        prev = checks.q_from(by[new.sample - 1][-1], samples[new.sample - 1], g)
        q = checks.q_from(new, s, g)
        assert abs(checks.w.kin.tcp_pose(q, g.arm)[2, 0]) >= UPRIGHT
        c = checks.check(checks.slider_point(q, g), s, g, prev, q_arm=new.q_arm, margin=False)
        assert c.ok, (new.sample, c.why)
        assert not checks.sweep_collides(prev, q, arm, checks.scene(s, g, c.cable))
        assert c.clearance >= checks.cable_margin


@pytest.mark.tasks("iii")
def test_the_slider_path_corners_are_rounded(raw_iii, monkeypatch):
    """Where two shortcuts meet the slider arm's path turns sharply and a timed move
    slows down through the turn; where the slider moves fast while the master moves
    slowly and back, the move goes at the slower of the two. Re-paced (the slider's
    share of its path at each sample the master's share of its way) and rounded (a
    Gaussian over the master's way between the master's stops; every changed step is
    re-checked in the test above), the master and the slider alone take less time."""
    from tamp_tether.cable import smooth
    from tamp_tether.cable.blend import blend_transitions

    sol, checks, samples, held, raw = raw_iii
    blended = blend_transitions(checks, raw, samples, held)
    rounded = smooth.smooth_slider(checks, blended, samples, held)
    monkeypatch.setattr(smooth, "ROUNDING", ())
    monkeypatch.setattr(smooth._Shortcuts, "repace", lambda self, i, j: None)
    sharp = smooth.smooth_slider(checks, blended, samples, held)

    by_r, by_s = rounded.by_sample(), sharp.by_sample()
    changed = [k for k in range(1, len(samples) - 1) if by_r[k][-1] is not by_s[k][-1]]
    assert len(changed) > 50
    t_rounded, t_sharp = _alone(sol, rounded).duration, _alone(sol, sharp).duration
    # re-paced rows lie on the slider's own path, at the master's share of its way
    sm = smooth._Shortcuts(checks, sharp, samples, held, sharp.by_sample(),
                           np.array([by_s[k][-1].q_arm for k in range(len(samples))]))
    i, j = max(((a, b) for a, b in itertools.pairwise(range(0, len(samples), 60))),
               key=lambda ab: np.ptp(sm.path[ab[0]:ab[1] + 1], axis=0).max())
    rows = sm._repaced(i, j)
    q = np.vstack([sm.path[i], rows, sm.path[j]])
    own = np.concatenate([[0.0], np.cumsum(np.max(np.abs(np.diff(q, axis=0)) / sm.vmax,
                                                  axis=1))])
    master = sm.progress[i:j + 1] - sm.progress[i]
    np.testing.assert_allclose(own / own[-1], master / master[-1], atol=0.02)
    assert t_rounded < t_sharp - 0.5


@pytest.mark.tasks("iii")
def test_between_two_holds_the_free_hand_goes_straight_on(solutions):
    """A let-go and the next grab close together: the free hand does not go home in
    between but on one straight joint line from where it lets go to where it grabs,
    tied to the master's samples and checked over them, where it waits half-way too."""
    sol = solutions["iii"]
    w, sc, task = sol.world, sol.scenario, sol.task
    free = w.kin.arms[sol.assistant.free_arm]
    home = task.q_start[free.q_index]
    pairs = [(a, b) for a, b in itertools.pairwise(sol.holds) if a.trail and b.lead
             and np.max(np.abs(a.release.segments[-1].path[-1] - home)) > 0.05]
    assert pairs
    gadget = load_gadget(sc.gadget.type, dict(sc.gadget.params), sc.source)
    checks = CableChecks(w, gadget, np.random.default_rng(0))
    samples = assistant_samples(w, task)
    tie = _Tie(checks, sol.assistant, samples)
    for a, b in pairs:
        back, out = a.release.segments[-1].path, b.hold.segments[0].path
        np.testing.assert_allclose(back[-1], out[0])  # on from where it stopped
        line = np.vstack([back, out])
        d = line[-1] - line[0]
        along = (line - line[0]) @ d / (d @ d)
        np.testing.assert_allclose(line, line[0] + along[:, None] * d, atol=1e-9)
        assert np.all(np.diff(along) >= -1e-12) and along[0] == 0
        assert along[-1] == pytest.approx(1.0, abs=1e-12)
        assert tie._free(a.trail, back) and tie._free(b.lead, out)
        wait = tuple(range(a.trail[-1] + 1, b.lead[0]))
        if wait:
            assert tie._free(wait, np.repeat(back[-1][None, :], len(wait), axis=0))


@pytest.mark.tasks("iii")
def test_a_transition_near_the_start_is_kept_only_where_it_cannot_be_the_first_pose(raw_iii):
    """Near the plan's start (no hold before it) the slider may start where a
    transition ends, earlier transitions included: a transition the blend keeps there
    is one whose final pose fails the kept-pose checks somewhere before it, and where
    the blend moved the first pose, the slider holds it from sample 0 on and every
    such step passes the checks of a kept pose."""
    from tamp_tether.cable.blend import START_SAMPLES, _start_there, blend_transitions

    _, checks, samples, held, raw = raw_iii
    blended = blend_transitions(checks, raw, samples, held)
    first_hold = next((k for k in range(len(samples)) if held[k]), len(samples))
    near = [k for k in sorted({st.sample for st in raw.steps if st.transition})
            if k <= min(START_SAMPLES, first_hold - 1)]
    kept = {st.sample for st in blended.steps if st.transition}
    for k in near:
        if k in kept:
            assert _start_there(checks, raw, samples, k) is None
    g = raw.grasp
    start = blended.steps[0]
    if not np.array_equal(start.q_arm, raw.steps[0].q_arm):
        for st in blended.steps:
            if not np.array_equal(st.q_arm, start.q_arm):
                break
            s = samples[st.sample]
            q = checks.q_from(st, s, g)
            c = checks.check(st.slider, s, g, q, q_arm=st.q_arm, first=st.sample == 0,
                             margin=False)
            assert c.ok, (st.sample, c.why)


class _Refusing(CableChecks):
    """The checks of a world in which the slider may not be anywhere new at some
    samples (as if something stood there)."""

    refuse: frozenset[int] = frozenset()

    def check(self, s_pt, sample, g, q_warm, q_arm=None, **kw):
        from tamp_tether.cable.checks import Check

        if q_arm is not None and sample.index in self.refuse:
            return Check(False, "refused by the test")
        return super().check(s_pt, sample, g, q_warm, q_arm=q_arm, **kw)


@pytest.mark.tasks("iii")
def test_a_shortcut_through_a_refused_sample_is_not_taken(raw_iii):
    """Where the check refuses a new slider pose, smoothing keeps Alg. 1's step, and
    shortcuts still go round it (before and after it)."""
    from tamp_tether.cable.smooth import smooth_slider

    _, checks, samples, held, raw = raw_iii
    free_run = smooth_slider(checks, raw, samples, held)
    moved = [b.sample for a, b in zip(raw.steps, free_run.steps, strict=True) if a is not b]
    refused = frozenset(moved[len(moved) // 3: len(moved) // 3 + 5])
    strict = _Refusing(checks.w, checks.gadget, np.random.default_rng(0), checks.opt)
    strict.refuse = refused
    out = smooth_slider(strict, raw, samples, held)
    by_raw, by_out = raw.by_sample(), out.by_sample()
    for k in refused:
        assert by_out[k] == by_raw[k]
    still = [b.sample for a, b in zip(raw.steps, out.steps, strict=True) if a is not b]
    assert still and not refused & set(still)


def _tie_of(sol):
    w, sc, task = sol.world, sol.scenario, sol.task
    gadget = load_gadget(sc.gadget.type, dict(sc.gadget.params), sc.source)
    checks = CableChecks(w, gadget, np.random.default_rng(0))
    samples = assistant_samples(w, task)
    return _Tie(checks, sol.assistant, samples)


@pytest.mark.tasks("i", "iii", "iv", "v")
def test_the_free_hand_holds_the_cable_as_the_master_arrives_and_lets_go_as_it_leaves(
        solutions):
    """The grab's approach onto the cable runs over the master's last samples before
    the window and ends on the grip as the master arrives; the let-go's depart runs
    over its first samples after; both pass the planner's check again, and a plan
    whose every grab and let-go is tied has no wait for them. (Over the Table I plans
    with tension holds: which holds the check lets the tie have depends on the plan.)"""
    from tamp_tether.timing.schedule import time_plan

    n_grabs = n_departs = 0
    for name in solutions:
        sol = solutions[name]
        if not sol.holds:
            continue
        tie = _tie_of(sol)
        tp = time_plan(sol)
        free = sol.world.kin.arms[sol.assistant.free_arm]
        grabs = [h for h in sol.holds if h.approach]
        departs = [h for h in sol.holds if h.depart]
        n_grabs += len(grabs)
        n_departs += len(departs)
        for h in grabs:
            approach = h.hold.segments[-1].path
            assert h.approach[-1] == h.start and h.lead[-1] == h.approach[0]
            assert tie._free(h.approach, approach, "onto")
            # the hand is on its grip when the master arrives at the window's first sample
            k = int(np.searchsorted(tp.t, tp.arrival_times[h.start] - 1e-9))
            np.testing.assert_allclose(tp.q[k][free.q_index], approach[-1], atol=1e-6)
            assert tp.arrival_times[h.approach[0]] < tp.arrival_times[h.start]
        for h in departs:
            depart = h.release.segments[0].path
            assert h.depart[0] == h.end and h.trail[0] == h.depart[-1]
            assert tie._free(h.depart, depart, "off")
        if all(h.approach for h in sol.holds) and all(h.depart or h.release is None
                                                         for h in sol.holds):
            assert tp.waits["cable_grabs"] == 0.0
    assert n_grabs and n_departs


@pytest.mark.tasks("iii")
def test_a_grip_the_cable_moves_away_from_is_refused(solutions):
    """Over the last step into the grip the slider -> source segment may move with the
    slider by at most GRAB_DRIFT from where the hand closes."""
    from dataclasses import replace

    from tamp_tether.cable.lockstep import GRAB_DRIFT

    sol = solutions["iii"]
    tie = _tie_of(sol)
    h = next(h for h in sol.holds if h.approach)
    rows = h.hold.segments[-1].path
    states = list(tie._states(h.approach, rows))
    q_grip, scene = states[-1]
    assert tie._drift_ok(q_grip, scene)  # on the segment it closes on
    a, b = (np.asarray(p, float) for p in scene.cable[-1])
    d = (b - a) / np.linalg.norm(b - a)
    side = np.cross(d, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    for shift, ok in ((0.5 * GRAB_DRIFT, True), (2.0 * GRAB_DRIFT, False)):
        moved = replace(scene, cable=(scene.cable[0], (a + shift * side, b + shift * side)))
        assert tie._drift_ok(q_grip, moved) is ok


def test_a_tied_move_starts_and_stops_smoothly_where_the_master_moves():
    """The hand's share of its path grows from a standstill at an eased end (no jump
    in its velocity while the master moves), at most _PEAK times as fast as the
    master's share, and unchanged at an end where the master stands still."""
    from tamp_tether.cable.lockstep import _PEAK, _ease

    s = np.linspace(0.0, 1.0, 2001)
    for eased in ((False, False), (True, False), (False, True), (True, True)):
        e = _ease(s, eased)
        slope = np.gradient(e, s)
        assert e[0] == 0.0 and e[-1] == pytest.approx(1.0) and np.all(np.diff(e) >= 0)
        assert np.max(slope) <= _PEAK[eased] + 1e-3
        assert (slope[0] < 1e-2) == eased[0] and (slope[-1] < 1e-2) == eased[1]


@pytest.mark.tasks("iii")
def test_a_transition_right_after_a_hold_is_made_while_the_master_goes_on(raw_iii,
                                                                           monkeypatch):
    """Where Alg. 1 moves the slider on its own at the first sample after a tension
    hold (no samples before it to move along), the blend keeps the slider there and
    lets it catch up with Alg. 1's poses over the samples after: no transition is
    left there, the slider meets Alg. 1's own pose a few samples on, every changed
    step passes the checks of a reused pose with the sweep from the step before, and
    the master stops less often than with that transition kept."""
    from tamp_tether.cable import blend

    sol, checks, samples, held, raw = raw_iii
    n = len(samples)
    after_hold = sorted({st.sample for st in raw.steps if st.transition
                         and held[st.sample - 1] and not held[st.sample]})
    assert after_hold, "task iii's raw slider plan has no transition right after a hold"
    blended = blend.blend_transitions(checks, raw, samples, held)
    by, raw_by = blended.by_sample(), raw.by_sample()
    g = blended.grasp
    arm = checks.w.kin.arms[g.arm]
    for k in after_hold:
        assert not any(st.transition for st in by[k])
        assert np.array_equal(by[k][-1].q_arm, by[k - 1][-1].q_arm)  # kept as it was
        e = next(j for j in range(k + 1, n) if by[j][-1] is raw_by[j][-1])
        assert e > k + 1
        for j in range(k + 1, e):
            st, s = by[j][-1], samples[j]
            prev = checks.q_from(by[j - 1][-1], samples[j - 1], g)
            q = checks.q_from(st, s, g)
            c = checks.check(checks.slider_point(q, g), s, g, prev, q_arm=st.q_arm,
                             margin=False)
            assert c.ok, (j, c.why)
            assert not checks.sweep_collides(prev, q, arm, checks.scene(s, g, c.cable))
    monkeypatch.setattr(blend, "_after", lambda *a: (None, "not tried"))
    kept = blend.blend_transitions(checks, raw, samples, held)
    assert sum(st.transition for st in blended.steps) < sum(st.transition for st in kept.steps)
    assert _alone(sol, blended).moves < _alone(sol, kept).moves


@pytest.mark.tasks("iii")
def test_a_grab_after_a_hold_prefers_the_grip_nearer_to_where_the_hand_comes_from(solutions):
    """At a hold point the free hand can grab the cable with its jaw either way along
    it; after a hold, the grip nearer (in time at the velocity limits) to the last one
    comes first, so that the hand need not turn its wrist half a turn in between."""
    from collections import Counter

    from tamp_tether.cable.hold import hold_grips

    sol = solutions["iii"]
    w, sc, task, plan = sol.world, sol.scenario, sol.task, sol.assistant
    kin = w.kin
    fa = kin.arms[plan.free_arm]
    vmax = np.asarray(kin.velocity_limits, dtype=float)[fa.q_index]
    gadget = load_gadget(sc.gadget.type, dict(sc.gadget.params), sc.source)
    checks = CableChecks(w, gadget, np.random.default_rng(0))
    samples = assistant_samples(w, task)
    h = sol.holds[1]
    start = samples[h.start]
    step = {s.sample: s for s in plan.steps if not s.transition}[start.index]
    q = start.q.copy()
    q[kin.arms[plan.grasp.arm].q_index] = step.q_arm
    q[fa.q_index] = w.home[fa.q_index]
    inside = [s for s in samples if h.window.first <= s.action <= h.window.last]

    def tcp(g):
        qq = q.copy()
        qq[fa.q_index] = g
        return kin.tcp_pose(qq, plan.free_arm)

    def pair(near):
        """The first two grips yielded at one hold point (the jaw either way)."""
        grips = [g[0][fa.q_index] for g in itertools.islice(
            hold_grips(checks, plan.grasp, plan.free_arm, start, q, step.cable, inside,
                       Counter(), near), 8)]
        for g, k in itertools.combinations(grips, 2):
            if np.linalg.norm(tcp(g)[:3, 3] - tcp(k)[:3, 3]) < 2e-3:
                return g, k
        raise AssertionError("no hold point with both grips")

    def way(a, b):
        return float(np.max(np.abs(a - b) / vmax))

    last = np.asarray(sol.holds[0].hold.segments[-1].path[-1], dtype=float)
    a, b = pair(last)
    assert way(a, last) <= way(b, last)
    assert tcp(a)[:3, 0] @ tcp(b)[:3, 0] < -0.99  # the jaw the other way round
    # starting near the farther one turns the order round
    a2, b2 = pair(b)
    assert way(a2, b) <= way(b2, b) and way(a2, b) < way(a, b)


def test_a_depart_that_leaves_the_move_home_no_room_is_tried_shorter():
    """A let-go's depart tied over the first samples after it is tried again over half
    as many each time (the move home after it gets the rest), then not tied."""
    from tamp_tether.cable.lockstep import _departs

    class Tie:
        def off(self, path, end, ceiling):
            m = min(ceiling - end + 1, 40)
            return (tuple(range(end, end + m)) if m >= 3 else (), path)

    class Release:
        segments = (type("S", (), {"path": "depart"}), type("S", (), {"path": "home"}))

    tied = [len(off) for off, _ in _departs(Tie(), Release(), 100, 160)]
    assert tied == [40, 20, 10, 5, 0]
