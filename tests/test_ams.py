"""Algorithm 1's control flow: candidate order, reuse, restart with another grasp."""

import json

import numpy as np
import pytest

from conftest import TASKS
from tamp_tether.cable.ams import AMSPlanner, AssistantBudgetSpent, AssistantFailed
from tamp_tether.cable.candidates import nexti, slider_candidates
from tamp_tether.cable.checks import CableChecks, Check
from tamp_tether.cable.slider import AMSOptions, SliderGrasp, chain
from tamp_tether.gadgets import load_gadget
from tamp_tether.task.trajectory import Sample


def test_nexti_stays_close_to_the_last_candidate():
    assert list(nexti(0, 13)) == [0, 1, 12, 2, 11, 3, 10, 4, 9, 5, 8, 6, 7]
    assert list(nexti(5, 13))[:5] == [5, 6, 4, 7, 3]
    for last in range(13):
        assert sorted(nexti(last, 13)) == list(range(13))
    assert sorted(nexti(1, 4)) == [0, 1, 2, 3]


def _planner(world, gadget, checks=CableChecks, options=None):
    """Alg. 1 asking ``checks`` (a subclass makes some constraints fail on purpose)."""
    return AMSPlanner(checks(world, gadget, np.random.default_rng(0), options))


@pytest.fixture
def ams(world, scenario):
    gadget = load_gadget(scenario.gadget.type, dict(scenario.gadget.params), scenario.source)
    return _planner(world, gadget)


def _resting_samples(world, scenario, n):
    T = scenario.tool_pose("start")
    return [Sample(k, 0, 0, world.home, T, frozenset(), "free") for k in range(n)]


def test_slider_candidates_are_found_for_a_resting_tool(ams, world, scenario):
    samples = _resting_samples(world, scenario, 4)
    plan = ams.plan(samples, world.home)
    assert len([s for s in plan.steps if not s.transition]) == 4
    first = plan.steps[0]
    t, _ = ams.checks.attach(samples[0])
    # on the sphere of its candidate (within omega -+ tolerance)
    assert np.linalg.norm(first.slider - t) == pytest.approx(
        ams.candidates.omegas[first.candidate])
    assert abs(np.linalg.norm(first.slider - t) - scenario.cable.omega) <= (
        scenario.cable.omega_tolerance)
    assert all(s.clearance > 0 for s in plan.steps)
    # the arm really holds the slider where the plan says
    q = world.home
    q[world.kin.arms[plan.grasp.arm].q_index] = first.q_arm
    T_tcp = world.kin.tcp_pose(q, plan.grasp.arm)
    np.testing.assert_allclose(T_tcp[:3, 3], first.slider + [0, 0, scenario.cable.slider.offset
                                                             / 2], atol=1e-4)


class _NoNewCandidates(CableChecks):
    """Every fresh candidate fails from sample ``k`` on (reuse checks still run)."""

    k = 2

    def check(self, s_pt, sample, g, q_warm, q_arm=None, **kw):
        if q_arm is None and sample.index >= self.k:
            return Check(False, "forced")
        return super().check(s_pt, sample, g, q_warm, q_arm=q_arm, **kw)


def test_no_candidate_falls_back_to_reusing_the_previous_pose(world, scenario):
    gadget = load_gadget(scenario.gadget.type, dict(scenario.gadget.params), scenario.source)
    ams = _planner(world, gadget, _NoNewCandidates)
    plan = ams.plan(_resting_samples(world, scenario, 5), world.home)
    cands = [s.candidate for s in plan.steps if not s.transition]
    assert cands[2:] == [-1, -1, -1] and cands[0] >= 0
    assert plan.reused >= 3  # (sample 1 may reuse too: new candidates need a margin)


class _KeptCollides(CableChecks):
    """From sample 2 on no new candidate passes and the kept pose collides; records the
    configuration the collision is named at."""

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self.named = []

    def check(self, s_pt, sample, g, q_warm, q_arm=None, **kw):
        if sample.index >= 2:
            return Check(False, "forced" if q_arm is None else "collision")
        return super().check(s_pt, sample, g, q_warm, q_arm=q_arm, **kw)

    def why_collision(self, q, sample, g, pts, touching):
        self.named.append((q.copy(), sample.index, g))
        return super().why_collision(q, sample, g, pts, touching)


def test_a_kept_pose_s_collision_is_named_with_the_master_where_it_is(world, scenario):
    """The pair a kept slider pose hits is looked for with the master at the sample
    where it hits (not at the sample before, where the pose was fine) and the slider
    arm where it was kept."""
    gadget = load_gadget(scenario.gadget.type, dict(scenario.gadget.params), scenario.source)
    ams = _planner(world, gadget, _KeptCollides)
    samples = _resting_samples(world, scenario, 4)
    j0 = world.kin.arms["master.rarm"].q_index[0]
    for k, s in enumerate(samples):  # the master's right shoulder turns sample by sample
        q = s.q.copy()
        q[j0] += 0.05 * k
        samples[k] = Sample(s.index, s.action, s.segment, q, s.T_world_tool, s.holders, s.kind)
    with pytest.raises(AssistantFailed) as err:  # the torso-turning grasps too
        ams.plan(samples, world.home, turned=True)
    assert err.value.sample == 2 and "reuse: " in str(err.value)
    q, at, g = ams.checks.named[-1]
    assert at == 2
    slider = chain(world.kin, g).q_index  # the last grasp tried turns the torso
    assert g.torso is not None and len(slider) == 7
    master = world.kin.arms["master.rarm"].q_index
    np.testing.assert_array_equal(q[master], samples[2].q[master])
    kept = ams.memo[g.index].steps[-1]
    assert kept.sample == 1
    np.testing.assert_array_equal(q[slider], kept.q_arm)


class _FirstGraspStuck(CableChecks):
    """The first slider grasp tried can neither find nor reuse a pose at sample 2."""

    stuck = -1

    def check(self, s_pt, sample, g, q_warm, q_arm=None, **kw):
        if g.index == self.stuck and sample.index >= 2:
            return Check(False, "forced")
        return super().check(s_pt, sample, g, q_warm, q_arm=q_arm, **kw)


def test_stuck_grasp_restarts_with_the_next_slider_grasp(world, scenario):
    gadget = load_gadget(scenario.gadget.type, dict(scenario.gadget.params), scenario.source)
    ams = _planner(world, gadget, _FirstGraspStuck)
    samples = _resting_samples(world, scenario, 4)
    ams.checks.stuck = ams.grasp_order(samples)[0].index
    plan = ams.plan(samples, world.home)
    assert plan.grasp.index != ams.checks.stuck and plan.grasps_tried >= 2


def test_a_kept_pose_keeps_the_cable_margin(ams, world, scenario):
    """isReusable asks the scenario's cable margin of the pose it keeps: the pose the
    plan kept passes with a margin just under its cable's clearance (beyond the tool
    exit) and is refused with one just over it."""
    ck = ams.checks
    assert ck.cable_margin == scenario.planner.clearance.cable == 0.005
    samples = _resting_samples(world, scenario, 2)
    plan = ams.plan(samples, world.home)
    g, st = plan.grasp, plan.steps[-1]
    q = ck.q_from(st, samples[1], g)
    idx = world.kin.arms[g.arm].q_index
    scene = ck.scene(samples[1], g, st.cable)
    seg2 = world.collision.segment_clearance(q, scene, *scene.cable[1]).distance
    room = min(seg2, ck._exit_clearance(q, scene))
    assert room >= 0.005
    for m, ok in ((room - 0.001, True), (room + 0.001, False)):
        ck.cable_margin = m
        c = ck.check(st.slider, samples[1], g, q, q_arm=q[idx])
        assert c.ok == ok and (ok or c.why == "cable clearance below the margin"), (m, c.why)


class _AllStuck(CableChecks):
    def check(self, s_pt, sample, g, q_warm, q_arm=None, **kw):
        if sample.index >= 1:
            return Check(False, "bend at the slider")
        return super().check(s_pt, sample, g, q_warm, q_arm=q_arm, **kw)


def test_failure_names_the_sample_and_the_constraint(world, scenario):
    gadget = load_gadget(scenario.gadget.type, dict(scenario.gadget.params), scenario.source)
    ams = _planner(world, gadget, _AllStuck)
    with pytest.raises(AssistantFailed) as err:
        ams.plan(_resting_samples(world, scenario, 3), world.home)
    assert err.value.sample == 1 and "bend at the slider" in str(err.value)


def test_alg1_s_work_budget_ends_it_exactly_where_it_is_spent(world, scenario):
    """Six resting samples take six of Alg. 1's samples: a budget of six plans them, a
    budget of four stops at the fifth sample, saying so (the same way twice)."""
    gadget = load_gadget(scenario.gadget.type, dict(scenario.gadget.params), scenario.source)
    samples = _resting_samples(world, scenario, 6)
    ams = _planner(world, gadget, options=AMSOptions(max_samples=6))
    ams.plan(samples, world.home)
    assert ams.evaluated == 6
    messages = []
    for _ in range(2):
        ams = _planner(world, gadget, options=AMSOptions(max_samples=4))
        with pytest.raises(AssistantBudgetSpent) as err:
            ams.plan(samples, world.home)
        assert ams.evaluated == 4
        messages.append(str(err.value))
    assert messages[0] == messages[1]
    assert "work budget is spent (4 master samples gone through)" in messages[0]
    assert "at master sample 4 (action 0)" in messages[0]


@pytest.mark.parametrize("failures", [0, 1])
def test_a_spent_work_budget_ends_the_solve_as_a_failure_to_plan(monkeypatch, tmp_path,
                                                                  failures):
    """Alg. 1's budget spent at the master's first plan, or after a replan around an
    Alg. 1 failure: `solve` ends with no plan, saying where the budget was spent and
    (after a replan) what the assistant failed at before; not an internal error (it
    was one until 2026-12-25: the exception was made again with a message only)."""
    from tamp_tether.cli import main
    from tamp_tether.scenario.loader import load_scenario
    from tamp_tether.solver import solve

    calls = []

    def plan(self, samples, q_start, held=None, exclude=frozenset(), hold_ok=None,
             turned=False):
        calls.append(len(samples))
        if len(calls) <= failures:
            raise AssistantFailed("assistant: stuck here (forced)", 5, samples[5].action,
                                  "forced")
        raise AssistantBudgetSpent(40_000, 2, 7, samples[7].action)

    monkeypatch.setattr(AMSPlanner, "plan", plan)
    with pytest.raises(AssistantBudgetSpent) as err:
        solve(load_scenario(TASKS["iii"]))
    text = str(err.value)
    assert len(calls) == failures + 1
    assert text.startswith("assistant: Alg. 1's work budget is spent (40000 master samples")
    assert err.value.at[0] == 7 and "slider grasp 2 at master sample 7" in text
    assert ("after 1 replans of the master" in text and "stuck here (forced)" in text
            ) == bool(failures)
    out = tmp_path / "p.plan.json"
    calls.clear()
    assert main(["solve", str(TASKS["iii"]), "--out", str(out)]) == 1
    written = json.loads(out.read_text())
    assert written["status"] == "no_plan" and "work budget is spent" in written["reason"]


def test_lookahead_prefers_a_candidate_that_stays_valid(world, scenario):
    """The candidate taken first is blocked three samples later: with look-ahead the
    planner takes another one from the start instead of waiting to be cornered."""
    from dataclasses import replace

    from tamp_tether.cable.slider import AMSOptions

    gadget = load_gadget(scenario.gadget.type, dict(scenario.gadget.params), scenario.source)
    samples = _resting_samples(world, scenario, 6)
    plain = _planner(world, gadget, options=replace(AMSOptions(), lookahead=0)).plan(
        samples, world.home)
    i0 = plain.steps[0].candidate
    candidates = slider_candidates(scenario.cable)
    assert i0 >= 0

    class _BlockedLater(CableChecks):
        def check(self, s_pt, sample, g, q_warm, q_arm=None, **kw):
            t, R = self.attach(sample)
            if sample.index >= 3 and np.allclose(s_pt, candidates.point(i0, t, R)):
                return Check(False, "forced")
            return super().check(s_pt, sample, g, q_warm, q_arm=q_arm, **kw)

    ahead = _planner(world, gadget, _BlockedLater, replace(AMSOptions(), lookahead=3)).plan(
        samples, world.home)
    assert ahead.grasp == plain.grasp or ahead.grasps_tried > 1
    firsts = [s for s in ahead.steps if not s.transition]
    assert firsts[0].candidate not in (i0, -1)
    assert all(not np.allclose(s.slider, plain.steps[0].slider) for s in firsts[3:])


def test_a_gadget_constraint_is_checked_and_named(world, scenario):
    """A gadget's check_shape is a constraint of Alg. 1: a reel whose cable would be
    too long for every candidate stops the assistant with the gadget's reason."""
    from tamp_tether_balancer import Balancer

    class ShortReel(Balancer):
        def check_shape(self, shape):
            return "cable budget exceeded" if shape.length > 0.5 else None

    reel = ShortReel.from_params(dict(scenario.gadget.params), scenario.source)
    planner = _planner(world, reel)
    with pytest.raises(AssistantFailed) as err:
        planner.plan(_resting_samples(world, scenario, 2), world.home)
    assert err.value.sample == 0 and "gadget: cable budget exceeded" in str(err.value)
    # the same reel without the limit plans
    plain = Balancer.from_params(dict(scenario.gadget.params), scenario.source)
    _planner(world, plain).plan(
        _resting_samples(world, scenario, 2), world.home)


class _KeptCollidesAt(CableChecks):
    """The slider kept where it was collides with the master from sample ``k`` on."""

    k = 10**9

    def check(self, s_pt, sample, g, q_warm, q_arm=None, **kw):
        if q_arm is not None and sample.index >= self.k:
            return Check(False, "collision")
        return super().check(s_pt, sample, g, q_warm, q_arm=q_arm, **kw)


def test_a_move_to_a_far_candidate_starts_from_a_state_that_is_checked(world, scenario):
    """The master arrives at a sample with the slider where it was, then waits while
    the slider moves to a far candidate: that arrival state is checked like a reused
    pose. The tool is 10 cm further on at sample 2 (every candidate is far); when the
    kept pose collides there, no move may start there."""
    gadget = load_gadget(scenario.gadget.type, dict(scenario.gadget.params), scenario.source)
    samples = _resting_samples(world, scenario, 4)
    for k in (2, 3):
        T = samples[k].T_world_tool.copy()
        T[2, 3] += 0.10
        samples[k] = Sample(k, 0, 0, world.home, T, frozenset(), "free")
    ok = _planner(world, gadget, _KeptCollidesAt).plan(samples, world.home)
    assert any(s.transition and s.sample == 2 for s in ok.steps)
    ams = _planner(world, gadget, _KeptCollidesAt)
    ams.checks.k = 2
    with pytest.raises(AssistantFailed) as err:
        ams.plan(samples, world.home)
    assert err.value.sample == 2
    assert "master arrives with the slider kept: collision" in str(err.value)


class _CorneredAt(CableChecks):
    """From sample ``k`` on, the slider kept where it was fails, and so does every
    slider point at candidate ``blocked`` (any roll, any distance of its direction)."""

    k = 10**9
    blocked = 0
    candidates = None

    def check(self, s_pt, sample, g, q_warm, q_arm=None, **kw):
        if sample.index >= self.k and not kw.get("coarse"):
            t, R = self.attach(sample)
            d = self.candidates.directions[self.blocked]
            if q_arm is not None or np.linalg.norm(s_pt - t - R @ d * self.omega) < 0.03:
                return Check(False, "forced")
        return super().check(s_pt, sample, g, q_warm, q_arm=q_arm, **kw)


def test_a_dead_end_is_bridged_from_a_sample_before_it(world, scenario, monkeypatch):
    """The slider follows one candidate; from sample 4 on that candidate and the kept
    pose fail, and every other candidate is too far to move to with the master
    arrived (the kept pose fails). Alg. 1 goes back and moves the slider at sample 3
    to a candidate it can follow through sample 4, instead of giving up the grasp."""
    from dataclasses import replace

    from tamp_tether.cable import ams as ams_mod
    from tamp_tether.cable.slider import AMSOptions

    gadget = load_gadget(scenario.gadget.type, dict(scenario.gadget.params), scenario.source)
    samples = _resting_samples(world, scenario, 7)
    opt = replace(AMSOptions(), lookahead=0)
    plain = _planner(world, gadget, options=opt).plan(samples, world.home)
    i0 = plain.steps[0].candidate
    assert i0 >= 0 and all(s.candidate in (i0, -1) for s in plain.steps)

    def cornered():
        planner = _planner(world, gadget, _CorneredAt, opt)
        planner.checks.k, planner.checks.blocked = 4, i0
        planner.checks.candidates = planner.candidates
        return planner

    monkeypatch.setattr(ams_mod, "BRIDGE_BACK", ())
    with pytest.raises(AssistantFailed) as err:
        only = cornered()
        only.plan(samples[:5], world.home, exclude=frozenset(
            g.index for g in only.grasp_order(samples) if g != plain.grasp))
    assert err.value.sample == 4 and "not reusable" in str(err.value)

    monkeypatch.setattr(ams_mod, "BRIDGE_BACK", (1, 2))
    planner = cornered()
    bridged = planner.plan(samples, world.home)
    assert bridged.grasp == plain.grasp
    own = [s for s in bridged.steps if not s.transition]
    assert [s.sample for s in own] == list(range(7))
    assert own[3].candidate not in (i0, -1)  # moved at sample 3
    assert any(s.transition and s.sample == 3 for s in bridged.steps)
    # every step from sample 3 on passes the constraints again, and none is at the
    # blocked candidate from sample 4 on
    ck = CableChecks(world, gadget, np.random.default_rng(0), opt)
    for s in own[3:]:
        q = ck.q_from(s, samples[s.sample], bridged.grasp)
        assert ck.check(s.slider, samples[s.sample], bridged.grasp, q, q_arm=s.q_arm).ok
    t, R = ck.attach(samples[4])
    assert np.linalg.norm(own[4].slider - planner.candidates.point(i0, t, R)) > 0.03
    # the states it chose (up to BRIDGE_AHEAD samples past the dead end at 4, here
    # the last sample) depend on the samples through there
    marks = planner.memo[bridged.grasp.index]
    assert marks.upto == {4: 6, 5: 6, 6: 6}


def test_the_slider_hand_s_reach_bound_never_refuses_a_pose_the_ik_reaches(scenario, world):
    """``Kinematics.hand_reach`` bounds the hand's distance from the arm's first joint
    over random configurations, and is no loose sum (within 20 % of the farthest seen);
    a slider pose ``CableChecks.beyond_reach`` refuses (the yaw free or set) is one the
    IK with restarts never reaches, and it refuses some of a box around the assistant."""
    from tamp_tether.world import AxisTarget, IKOptions, PoseTarget

    kin = world.kin
    arm = "assistant.larm"
    a = kin.arms[arm]
    bound = kin.hand_reach(arm)
    rng = np.random.default_rng(3)
    q = world.home.copy()
    far = 0.0
    for _ in range(500):
        q[a.q_index] = rng.uniform(a.lower, a.upper)
        T0, Th = kin.frame_poses(q, [a.joints[0], a.hand_link])
        far = max(far, float(np.linalg.norm(Th[:3, 3] - T0[:3, 3])))
    assert far <= bound and far >= 0.8 * bound

    ck = CableChecks(world, load_gadget(scenario.gadget.type, dict(scenario.gadget.params),
                                        scenario.source), np.random.default_rng(0))
    shoulder = kin.frame_pose(world.home, a.joints[0])[:3, 3]
    refused = reached = 0
    for k in range(60):
        g = SliderGrasp(0, arm, 1.0 if k % 2 else -1.0, scenario.cable.slider.offset)
        d = rng.normal(size=3)
        centre = shoulder + d / np.linalg.norm(d) * rng.uniform(0.45, 0.8)
        yaw = None if k % 3 else float(rng.uniform(-np.pi, np.pi))
        if yaw is None:
            target = AxisTarget(a.tcp_frame, centre, np.array([1.0, 0, 0]),
                                np.array([0.0, 0.0, g.up]))
        else:
            T = np.eye(4)
            x, z = np.array([0.0, 0.0, g.up]), np.array([np.cos(yaw), np.sin(yaw), 0.0])
            T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, centre
            target = PoseTarget(a.tcp_frame, T)
        res = world.ik.solve(world.home, [target], [arm], IKOptions(restarts=6),
                             np.random.default_rng(k))
        if ck.beyond_reach(centre, g, yaw):
            refused += 1
            assert not res.converged, (centre, yaw)
        reached += res.converged
    assert refused >= 10 and reached >= 5


def test_a_grasp_that_turns_the_torso_reaches_slider_poses_the_paper_s_cannot(ams, world):
    """The random suite's random_003 goal1 (the tool 0.79 m from the assistant, on
    its right): the left hand reaches across to few slider directions there with the
    torso at home (3 of the 73 at cable.omega on 2026-12-25), more with the torso turned
    (slider_grasps' last grasps: 12); where it does, the hand really holds the slider
    there, the torso at the grasp's turn and the other arm at its home."""
    from tamp_tether.cable.slider import slider_grasps

    grasps = slider_grasps(world, world.arms_of("assistant"))
    assert [g.torso is not None for g in grasps] == [False] * 4 + [True] * 4
    home = next(g for g in grasps if g.arm == "assistant.larm" and g.up > 0 and not g.torso)
    turned = next(g for g in grasps if g.arm == "assistant.larm" and g.up > 0 and g.torso)
    k = world.kin.q_index(turned.torso)
    q_turned = world.home
    q_turned[k] = turned.turn
    shoulder = world.kin.arms["assistant.larm"].joints[0]
    centre = np.array([*world.scenario.workcell.table.center, 0.0])

    def off(q):
        return np.linalg.norm((world.kin.frame_pose(q, shoulder)[:3, 3] - centre)[:2])

    assert off(q_turned) < off(world.home) - 0.05

    T = np.eye(4)
    c, s = np.cos(-2.9995), np.sin(-2.9995)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (0.3077, 0.3379, world.table.top + 0.02)
    sample = Sample(0, 0, 0, world.home, T, frozenset(), "free")
    ck = ams.checks
    t, R = ck.attach(sample)
    cands = ams.candidates
    found = {home.index: 0, turned.index: 0}
    only_turned = []
    for i in range(len(cands)):
        if cands.rolls[i] is not None or cands.omegas[i] != world.scenario.cable.omega:
            continue
        s_pt = cands.point(i, t, R)
        for g, q_warm in ((home, world.home), (turned, q_turned)):
            r = ck.check(s_pt, sample, g, q_warm, first=True)
            found[g.index] += r.ok
            if r.ok and g is turned:
                only_turned.append((s_pt, r.q))
    assert found[turned.index] >= found[home.index] + 5
    s_pt, q = only_turned[0]
    assert q[k] == pytest.approx(turned.turn)
    free = world.kin.arms["assistant.rarm"].q_index
    np.testing.assert_array_equal(q[free], world.home[free])
    T_tcp = world.kin.tcp_pose(q, "assistant.larm")
    np.testing.assert_allclose(T_tcp[:3, 3], s_pt + [0, 0, turned.b / 2], atol=1e-3)
    assert abs(T_tcp[2, 0]) > 0.99  # upright


@pytest.mark.parametrize("same_plan", [False, True], ids=["replanned", "same_plan"])
def test_the_torso_turning_grasps_come_in_only_after_the_papers_have_failed_enough_plans(
        monkeypatch, same_plan):
    """Alg. 1 runs the slider grasps that turn the assistant's torso only from the
    master's TURN_TORSO_AFTER-th replan on, after the paper's four at each: a plan the
    paper's grasps find within that many replans is the one they found before. A master
    plan the paper's grasps failed on is run again once the turned ones come in
    (``same_plan``: the master's search always returns the same plan)."""
    import tamp_tether.solver as solve_mod
    from tamp_tether.errors import PlanningFailed
    from tamp_tether.scenario.loader import load_scenario

    runs: list[tuple[int, int, bool]] = []  # (plan call, grasp, turns the torso)

    def attempt(self, g, samples, *args):
        runs.append((self.calls, g.index, g.torso is not None))
        return None, (5, "forced"), None

    monkeypatch.setattr(AMSPlanner, "_attempt", attempt)
    monkeypatch.setattr(solve_mod, "MAX_AMS_FEEDBACK", 3)
    monkeypatch.setattr(solve_mod, "TURN_TORSO_AFTER", 2)
    if same_plan:
        monkeypatch.setattr(solve_mod, "_route_around", lambda *args, **kwargs: None)
    with pytest.raises(PlanningFailed, match="forced"):
        solve_mod.solve(load_scenario(TASKS["iii"]))
    calls = sorted({c for c, _, _ in runs})
    if same_plan:  # run at replan 0 (the paper's grasps) and 2 (with the turned ones)
        assert calls == [1, 2]
        assert [t for k, _, t in runs if k == 2] == [False] * 4 + [True] * 4
        return
    assert len(calls) == 4  # the first plan and three replans
    for c in calls:
        mine = [(i, t) for k, i, t in runs if k == c]
        turned = [t for _, t in mine]
        if c <= 2:  # plan calls 1 and 2: the first plan and replan 1
            assert turned == [False] * 4
        else:  # every paper grasp, then every turned one
            assert turned == [False] * 4 + [True] * 4
            assert sorted(i for i, _ in mine) == list(range(8))


@pytest.mark.tasks("iii")
def test_candidates_that_fail_the_look_ahead_by_their_point_alone_are_skipped_to_the_same_plan(
        raw_iii, monkeypatch):
    """Once Alg. 1 keeps a fallback at a sample, a candidate whose slider point fails the
    look-ahead sample's point-only tests is not moved to (no IK, no transition): it
    could only have become a fallback. Alg. 1 on task iii's master plan gives the same
    slider plan with every candidate moved to as with the skip, and the skip happens."""
    from tamp_tether.cable.hold import HoldTest, hold_windows
    from tamp_tether.cable.moves import SliderMoves

    sol, checks, samples, held, fast = raw_iii  # Alg. 1 as the planner runs it
    w, task = sol.world, sol.task
    fails_ahead = SliderMoves.fails_ahead
    skips, asked = [], []

    def never(self, s_pt, frame):  # every candidate moved to; the skips it would make
        asked.append(s_pt)
        if fails_ahead(self, s_pt, frame):
            skips.append(s_pt)
        return False

    monkeypatch.setattr(SliderMoves, "fails_ahead", never)
    ams = _planner(w, checks.gadget)
    full = ams.plan(samples, task.q_start, held,
                    hold_ok=HoldTest(ams.checks).use(samples, hold_windows(task.actions)))
    assert skips and len(skips) < len(asked)
    assert fast.grasp == full.grasp and len(fast.steps) == len(full.steps)
    for a, b in zip(fast.steps, full.steps, strict=True):
        assert (a.sample, a.transition, a.candidate, a.clearance, a.wait_why) == (
            b.sample, b.transition, b.candidate, b.clearance, b.wait_why)
        for x, y in ((a.q_arm, b.q_arm), (a.slider, b.slider), (a.cable, b.cable),
                     (a.cable_before, b.cable_before)):
            assert (x is None and y is None) or np.array_equal(x, y)


def test_a_sweep_that_brings_an_arm_within_the_cable_margin_between_its_ends_fails(
        scenario, world):
    """An arm of the master passes a cable segment 3 mm off between two steps of a
    sweep whose ends both keep the cable's margin, touching nothing (the first of the
    arm's joints, and sweep lengths, for which such a cable is found): the sweep
    fails for the margin; with no margin asked it passes, and so it does when the
    slider arm is the one that moves (the cable goes with it, not checked so)."""
    from tamp_tether.world import Scene

    ck = CableChecks(world, load_gadget(scenario.gadget.type, dict(scenario.gadget.params),
                                        scenario.source), np.random.default_rng(0))
    margin = ck.cable_margin
    assert margin > 0.003
    kin = world.kin
    arm = kin.arms["master.rarm"]
    step = ck.opt.sweep_step
    far = (np.array([2.0, 2.0, 2.5]), np.array([2.0, 2.0, 2.6]))  # segment 1: far away

    def found(j: int, k: int):
        def at(theta: float):
            q = world.home.copy()
            q[j] += theta
            return q

        p = kin.tcp_pose(at(0.0), arm.name)[:3, 3]
        v = kin.tcp_pose(at(1e-4), arm.name)[:3, 3] - p  # the hand's way
        axis = np.cross(v, [0.0, 0.0, 1.0])
        axis /= np.linalg.norm(axis)
        u = np.cross(axis, v)
        u /= np.linalg.norm(u)

        def scene(s: float) -> Scene:
            c = p + s * u
            return Scene(cable=(far, (c - 0.03 * axis, c + 0.03 * axis)))

        def offset(q) -> float:  # along u: leaves 3 mm at q
            lo, hi = 0.0, 0.3
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                if ck.clearance(q, scene(mid)) < 0.003:
                    lo = mid
                else:
                    hi = mid
            return hi

        theta = 0.0  # where the arm passes nearest, the cable 3 mm off there
        for _ in range(3):
            s = offset(at(theta))
            grid = theta + np.linspace(-0.05, 0.05, 51)
            theta = float(grid[np.argmin([ck.clearance(at(t), scene(s)) for t in grid])])
        q_mid = at(theta)
        sc = scene(offset(q_mid))
        q_from, q_to = at(theta - k * step), at(theta + k * step)  # q_mid a step between
        if (0.0025 < ck.clearance(q_mid, sc) < margin and ck.clearance(q_from, sc) >= margin
                and ck.clearance(q_to, sc) >= margin
                and not world.collision.in_collision(q_mid, sc)):
            return q_from, q_to, sc
        return None

    for j in arm.q_index:
        for k in (2, 3, 4):
            hit = found(int(j), k)
            if hit is not None:
                q_from, q_to, sc = hit
                slider_arm = kin.arms["assistant.larm"]  # stays
                assert ck.sweep_collides(q_from, q_to, slider_arm, sc)
                assert not ck.sweep_collides(q_from, q_to, arm, sc)
                ck.cable_margin = 0.0
                assert not ck.sweep_collides(q_from, q_to, slider_arm, sc)
                return
    pytest.fail("no joint of the arm passes a cable between two sweep ends")
