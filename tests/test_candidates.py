"""The slider candidates of Alg. 1: the paper preset, the wide preset, their order."""

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest

from conftest import WORKCELL
from tamp_tether.cable.ams import AMSPlanner
from tamp_tether.cable.candidates import (
    BEND_MARGIN_DEG,
    REFINE_RADIUS,
    ROLL_LEVER,
    grid_directions,
    nexti,
    slider_candidates,
)
from tamp_tether.cable.checks import CableChecks
from tamp_tether.errors import ScenarioError
from tamp_tether.gadgets import load_gadget
from tamp_tether.scenario import load_scenario
from tamp_tether.world import build_world


def _wide(cable, **kw):
    return slider_candidates(replace(cable, candidates="wide", **kw))


def test_the_default_preset_is_the_wide_one(scenario):
    assert scenario.cable.candidates == "wide"  # measured best: docs/benchmark.md


def test_the_paper_preset_is_the_papers_13_candidates_in_its_order(scenario):
    c = slider_candidates(replace(scenario.cable, candidates="paper"))
    expected = [(0.0, 0.0, 1.0)] + [
        (math.sin(th) * math.cos(ga), math.sin(th) * math.sin(ga), math.cos(th))
        for th in (math.radians(30), math.radians(60))
        for ga in (math.radians(60 * k) for k in range(6))]
    np.testing.assert_allclose(c.directions, expected, atol=1e-12)
    assert c.omegas.tolist() == [0.325] * 13
    assert c.rolls == (None,) * 13
    # Alg. 1's order: i_last, i_last + 1, i_last - 1, ... on the paper's numbering
    assert list(c.order(0)) == [0, 1, 12, 2, 11, 3, 10, 4, 9, 5, 8, 6, 7]
    assert list(c.order(5))[:5] == [5, 6, 4, 7, 3]
    assert all(list(c.order(i)) == list(nexti(i, 13)) for i in range(13))
    # the scenario's own list is the same one
    np.testing.assert_array_equal(scenario.candidate_directions(), c.directions)


def test_the_wide_preset_keeps_the_cable_constraints(scenario):
    cable = scenario.cable
    c = _wide(cable)
    assert len(c) > 13
    th = c.thetas()
    top = min(math.pi / 2, cable.max_bend - math.radians(BEND_MARGIN_DEG))
    assert th.max() == pytest.approx(top)  # theta up to 90 deg, inside the bend limit
    assert np.all(th <= math.pi / 2 + 1e-12)
    lo, hi = cable.omega - cable.omega_tolerance / 2, cable.omega + cable.omega_tolerance / 2
    assert set(np.round(c.omegas, 9)) == {round(lo, 9), cable.omega, round(hi, 9)}
    assert np.all(np.abs(c.omegas - cable.omega) <= cable.omega_tolerance)
    np.testing.assert_allclose(np.linalg.norm(c.directions, axis=1), 1.0)
    assert {r for r in c.rolls} > {None}  # the slider hand turned about the cable too
    # finer than the paper's: every paper candidate is one of them
    paper = slider_candidates(cable)
    for d in paper.directions:
        assert np.min(np.linalg.norm(c.directions - d, axis=1)) < 1e-9
    # an explicit omega_range and extra angles are honoured
    c2 = _wide(cable, omega_range=(0.3, 0.33), theta=(math.radians(20),))
    assert set(np.round(c2.omegas, 9)) == {0.3, 0.325, 0.33}
    assert np.any(np.abs(c2.thetas() - math.radians(20)) < 1e-9)
    # with a tighter bend limit the top ring moves in
    c3 = _wide(cable, max_bend=math.radians(70))
    assert c3.thetas().max() == pytest.approx(math.radians(67))


def test_the_wide_order_starts_at_the_last_candidate_and_grows_in_distance(scenario):
    c = _wide(scenario.cable)
    n = len(c)
    r = np.array([0.0 if x is None else x for x in c.rolls])
    p = c.offsets
    refine = np.array(c.refine)
    assert refine.any() and not refine[0]
    for last in (0, 7, n // 2, n - 1):
        order = list(c.order(last))
        assert order[0] == last and len(set(order)) == len(order)
        turn = np.abs(np.arctan2(np.sin(r - r[last]), np.cos(r - r[last])))
        cost = np.round(np.linalg.norm(p - p[last], axis=1) + ROLL_LEVER * turn, 9)
        assert np.all(np.diff(cost[order]) >= 0)
        for a, b in itertools.pairwise(order):  # ties go by index
            if cost[a] == cost[b]:
                assert a < b
        # every direction is tried; its other distances and rolls only near the last
        expected = {i for i in range(n) if not refine[i] or cost[i] <= REFINE_RADIUS}
        assert set(order) == expected
        assert len(order) < n
    # the nearest other candidate of the straight-up one is the same direction at
    # another distance, not a candidate across the cone
    first = list(c.order(0))[1]
    assert c.thetas()[first] == 0.0


def test_grid_directions_put_theta_zero_first():
    d = grid_directions((0.0, math.radians(45)), (0.0, math.pi))
    assert d.shape == (3, 3) and d[0].tolist() == [0.0, 0.0, 1.0]


@pytest.fixture(scope="module")
def wide_world(scenario):
    return build_world(replace(scenario, cable=replace(scenario.cable, candidates="wide")))


@pytest.fixture(scope="module")
def master_plan(solutions):
    """The master's plan of task iii and its samples (the suite's shared tms+ams
    solve)."""
    from tamp_tether.solver import assistant_samples

    sol = solutions["iii"]
    task = sol.task
    samples = assistant_samples(sol.world, task)
    return task, samples


@pytest.mark.slow
@pytest.mark.tasks("iii")
def test_alg1_with_the_wide_preset_plans_a_master_motion(wide_world, master_plan):
    """The pick and the first transfer of task iii: Alg. 1 over the wide candidates
    finds a slider pose for every sample, and each re-checks clear."""
    task, samples = master_plan
    w = wide_world
    sc = w.scenario
    part = [s for s in samples if s.action <= 1]
    assert len(part) > 20
    gadget = load_gadget(sc.gadget.type, dict(sc.gadget.params), sc.source)
    ams = AMSPlanner(CableChecks(w, gadget, np.random.default_rng(0)))
    assert ams.candidates.preset == "wide"
    plan = ams.plan(part, task.q_start)
    own = [st for st in plan.steps if not st.transition]
    assert [st.sample for st in own] == list(range(len(part)))
    idx = w.kin.arms[plan.grasp.arm].q_index
    for st in plan.steps:
        sample = part[st.sample]
        q = sample.q.copy()
        q[idx] = st.q_arm
        # the same constraints again, with the arm where the plan puts it (no IK)
        c = ams.checks.check(st.slider, sample, plan.grasp, q, q_arm=st.q_arm, margin=False,
                             tol=ams.checks.omega if st.transition else None)
        assert c.ok, (st.sample, c.why)
        assert st.clearance > 0
        t, _ = ams.checks.attach(sample)
        if not st.transition and st.candidate >= 0:
            assert abs(np.linalg.norm(st.slider - t) - sc.cable.omega) <= (
                sc.cable.omega_tolerance + 1e-9)


def _over(tmp_path, text):
    p = tmp_path / "sc.yaml"
    p.write_text(f"extends: {WORKCELL}\n{text}")
    return p


@pytest.mark.parametrize("text, key, expected", [
    ("cable: {candidates: widest}\n", "cable.candidates", "one of 'paper', 'wide'"),
    ("cable: {candidates: wide, omega_range: [0.34, 0.31]}\n", "cable.omega_range",
     "smallest <= largest"),
    ("cable: {omega_range: [0.2, 0.33]}\n", "cable.omega_range",
     "within cable.omega -+ cable.omega_tolerance"),
])
def test_bad_candidate_settings_name_the_file_and_the_key(tmp_path, text, key, expected):
    p = _over(tmp_path, text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(p)
    assert err.value.file == str(p) and err.value.key == key
    assert expected in str(err.value) and err.value.exit_code == 2
