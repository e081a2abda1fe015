"""The validator re-checks plans with the world model only and catches planted faults."""

import copy
import itertools
import json

import pytest

from conftest import SOLVED, TASKS
from tamp_tether.cli import main
from tamp_tether.export.planfile import plan_to_dict
from tamp_tether.timing.schedule import time_plan
from tamp_tether.validator import validate_plan

#: the tests of the shared plans read task iii's (see conftest.py)
pytestmark = pytest.mark.tasks("iii")


@pytest.fixture(scope="module")
def good(solutions):
    sol = solutions["iii"]
    return sol, plan_to_dict(sol, time_plan(sol))


def _whats(report):
    return {v.what for v in report.violations}


def test_a_planned_task_validates_clean(good):
    sol, plan = good
    report = validate_plan(sol.scenario, plan)
    assert report.ok, report.summary()
    assert report.samples > 1000


def test_joint_limit_breach_is_caught(good):
    sol, plan = good
    bad = copy.deepcopy(plan)
    traj = bad["trajectories"]["master"]
    j = traj["joint_names"].index("RARM_JOINT2")
    traj["points"][len(traj["points"]) // 2]["positions"][j] = 1.0  # upper limit is 0
    assert "joint position limit" in _whats(validate_plan(sol.scenario, bad))


def test_velocity_spike_is_caught(good):
    sol, plan = good
    bad = copy.deepcopy(plan)
    traj = bad["trajectories"]["assistant"]
    k = len(traj["points"]) // 3
    traj["points"][k]["positions"][0] += 0.2  # 0.2 rad in 20 ms, reported velocity unchanged
    assert "joint velocity limit (positions)" in _whats(validate_plan(sol.scenario, bad))


def test_cable_through_an_arm_is_caught(good):
    """The slider taken from the wrong hand: the cable runs to the free hand, parked at
    the assistant's side, straight through the robots."""
    sol, plan = good
    bad = copy.deepcopy(plan)
    a = bad["assistant"]
    a["slider_arm"], a["free_arm"] = a["free_arm"], a["slider_arm"]
    report = validate_plan(sol.scenario, bad)
    cable_hits = [v for v in report.violations if v.what == "collision" and "cable" in v.detail]
    assert cable_hits, report.summary()


def test_the_report_is_the_same_for_any_number_of_processes(good):
    """The instants' checks split over child processes: the same violations in the same
    order and the same smallest distances (the first at a tie) as in one process, on a
    plan with violations all along (the slider taken from the wrong hand) and with
    grasp faults checked in the parent (a carry said to hold nothing)."""
    sol, plan = good
    bad = copy.deepcopy(plan)
    a = bad["assistant"]
    a["slider_arm"], a["free_arm"] = a["free_arm"], a["slider_arm"]
    carry = next(s for act in bad["actions"] for s in act["segments"] if s["kind"] == "carry")
    carry["holding"] = []
    one = validate_plan(sol.scenario, bad, clearance=True)
    assert one.samples > 3 * 200  # three chunks at least
    times = [v.t for v in one.violations if v.what == "collision"]
    assert times[0] < one.duration / 3 and times[-1] > 2 * one.duration / 3
    assert {"tool let go in the air", "tool jumps"} & _whats(one)  # found in the parent
    for jobs in (2, 3):
        many = validate_plan(sol.scenario, bad, clearance=True, jobs=jobs)
        assert many.violations == one.violations
        assert many.clearances == one.clearances and many == one


def test_release_without_a_hold_is_caught(good):
    sol, plan = good
    bad = copy.deepcopy(plan)
    first = next(i for i, a in enumerate(bad["actions"]) if a["kind"] == "cable_hold")
    bad["actions"][first]["kind"] = "cable_release"  # the hold is gone
    assert "tool let go without a cable hold" in _whats(validate_plan(sol.scenario, bad))


def test_tool_jumping_between_hands_is_caught(good):
    sol, plan = good
    bad = copy.deepcopy(plan)
    pick = next(a for a in bad["actions"] if a["kind"] == "pick")
    pick["grasp"] = next(g["index"] for g in bad["grasps"] if g["index"] != pick["grasp"])
    assert "tool jumps" in _whats(validate_plan(sol.scenario, bad))


def test_tool_let_go_in_the_air_is_caught(good):
    """A carry whose hand is said to hold nothing: the tool would fall."""
    sol, plan = good
    bad = copy.deepcopy(plan)
    carry = next(s for a in bad["actions"] for s in a["segments"] if s["kind"] == "carry")
    carry["holding"] = []
    assert "tool let go in the air" in _whats(validate_plan(sol.scenario, bad))


def test_handover_is_checked_hand_to_hand(left_handover):
    """A real handover (a goal only the left hand reaches, no regrasp spot on that
    side): it passes the grasp-continuity checks; with the taking hand's grasp
    changed, it takes the tool where the giving hand does not hold it."""
    sc, sol = left_handover
    assert sol.n_handovers >= 1
    plan = plan_to_dict(sol, time_plan(sol))
    grasp_faults = {"tool jumps", "tool let go in the air", "tool held without a grasp"}
    assert not _whats(validate_plan(sc, plan)) & grasp_faults
    bad = copy.deepcopy(plan)
    h = next(a for a in bad["actions"] if a["kind"] == "handover")
    h["grasp"] = next(g["index"] for g in bad["grasps"] if g["index"] != h["grasp"])
    jumps = [v for v in validate_plan(sc, bad).violations if v.what == "tool jumps"]
    assert any(f"{h['to_arm']} takes the tool where it is not" in v.detail for v in jumps)


def test_validate_cli_exit_codes(good, tmp_path, capsys):
    _, plan = good
    ok = tmp_path / "ok.json"
    ok.write_text(json.dumps(plan))
    assert main(["validate", str(TASKS["iii"]), str(ok)]) == 0
    bad = copy.deepcopy(plan)
    bad["trajectories"]["master"]["points"][5]["positions"][0] = 9.0
    broken = tmp_path / "bad.json"
    broken.write_text(json.dumps(bad))
    capsys.readouterr()
    assert main(["validate", str(TASKS["iii"]), str(broken)]) == 1
    assert "joint position limit" in capsys.readouterr().out
    (tmp_path / "junk.json").write_text("{not json")
    assert main(["validate", str(TASKS["iii"]), str(tmp_path / "junk.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "junk.json" in err[0]


@pytest.mark.parametrize("task", list(SOLVED))
def test_every_shipped_task_plan_validates_clean(solutions, task):
    sol = solutions[task]
    report = validate_plan(sol.scenario, plan_to_dict(sol, time_plan(sol)))
    assert report.ok, report.summary(limit=5)


def test_validate_refuses_nan_joint_positions_instead_of_passing_them(good, tmp_path, capsys):
    """NaN compares false with every limit: the reader refuses it, naming the key."""
    _, plan = good
    bad = copy.deepcopy(plan)
    bad["trajectories"]["master"]["points"][7]["positions"][1] = float("nan")
    path = tmp_path / "nan.json"
    path.write_text(json.dumps(bad))
    capsys.readouterr()
    assert main(["validate", str(TASKS["iii"]), str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.strip() == (
        f"tamp-tether validate: {path}: trajectories.master.points[7].positions[1]: "
        "expected a finite number, got NaN")


def test_validate_refuses_a_plan_made_for_another_scenario(good, tmp_path, capsys):
    _, plan = good
    path = tmp_path / "iii.json"
    path.write_text(json.dumps(plan))
    capsys.readouterr()
    assert main(["validate", str(TASKS["ii"]), str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scenario.content_hash: expected" in err[0]
    assert ("a plan made for scenario 'task_iii_mid_spot', not 'task_ii_mid_spot'"
            in err[0])


def test_the_clearance_report_is_each_class_smallest_distance(good):
    """validate_plan(clearance=True): per class of pairs, the smallest distance over the
    re-check's samples, with its pair; for the robots' classes it equals an
    exhaustive distance computation over every pair at every sample (below the
    report's 10 mm; above, the class says so)."""
    import numpy as np
    import pinocchio as pin

    from tamp_tether.validator import CLEARANCE_WITHIN, _Timeline
    from tamp_tether.world import build_world
    from tamp_tether.world.collision import CLEARANCE_CLASSES, Scene

    sol, plan = good
    report = validate_plan(sol.scenario, plan, clearance=True)
    assert report.ok and list(report.clearances) == list(CLEARANCE_CLASSES)
    world = build_world(sol.scenario)
    cw = world.collision
    tl = _Timeline(plan, world, "plan")
    mode = cw._mode(Scene())
    pairs = cw._active_pairs(mode)
    gd = pin.GeometryData(cw.geom_model)
    best: dict[str, tuple[float, str, str]] = {}
    for t in tl.times():
        pin.computeDistances(cw.model, cw._data, cw.geom_model, gd, tl.at(t))
        for k in pairs:
            ia, ib = cw._pair_bodies[k]
            cls = cw._class_of(ia, ib)
            d = gd.distanceResults[k].min_distance
            if cls.startswith("robot") and d < best.get(cls, (np.inf,))[0]:
                best[cls] = (d, cw._bodies[ia].name, cw._bodies[ib].name)
    measured = 0
    for cls in ("robot_robot", "robot_self", "robot_environment"):
        got = report.clearances[cls]
        d, a, b = best[cls]
        if d < CLEARANCE_WITHIN:
            measured += 1
            assert got.distance == pytest.approx(d, abs=1e-6), (cls, got, a, b)
            # the pair named is that close at the time named
            pin.computeDistances(cw.model, cw._data, cw.geom_model, gd, tl.at(got.t))
            named = min(gd.distanceResults[k].min_distance for k in pairs
                        if (cw._bodies[cw._pair_bodies[k][0]].name,
                            cw._bodies[cw._pair_bodies[k][1]].name) == (got.body_a, got.body_b))
            assert named == pytest.approx(got.distance, abs=1e-6)
        else:
            assert got.distance is None
    assert measured >= 1  # the test sees a measured class


def test_validate_cli_prints_the_clearance_per_class(good, tmp_path, capsys):
    _, plan = good
    ok = tmp_path / "ok.json"
    ok.write_text(json.dumps(plan))
    capsys.readouterr()
    assert main(["validate", str(TASKS["iii"]), str(ok), "--clearance"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("valid: ") and out[1].startswith("clearance (")
    assert [line.split(":")[0].strip() for line in out[2:]] == [
        "robot_robot", "robot_self", "robot_environment", "tool_slider", "cable"]
    assert any(" mm, " in line and " at t = " in line for line in out[2:])


def _densified(plan, windows, n=10):
    """The plan with ``n - 1`` points inserted, on the straight joint line, between any
    two trajectory points that overlap one of the time ``windows`` (the same motion,
    re-checked ten times as often there)."""
    import numpy as np

    out = copy.deepcopy(plan)
    for tr in out["trajectories"].values():
        pts = tr["points"]
        new = [pts[0]]
        for p0, p1 in itertools.pairwise(pts):
            t0, t1 = p0["time_from_start"], p1["time_from_start"]
            if any(t0 <= b and t1 >= a for a, b in windows) and t1 > t0:
                for k in range(1, n):
                    f = k / n
                    new.append({key: (t0 + f * (t1 - t0)) if key == "time_from_start" else
                                list((1 - f) * np.asarray(p0[key]) + f * np.asarray(p1[key]))
                                for key in p0})
            new.append(p1)
        tr["points"] = new
    return out


@pytest.fixture(scope="module")
def certified(good):
    sol, plan = good
    return validate_plan(sol.scenario, plan, clearance=True, certify=True)


def test_the_certified_clearance_is_kept_between_the_samples(good, certified):
    """validate_plan(certify=True) on a real plan: every class certified above zero and
    at most its sampled smallest distance, nothing left uncertified; and where the
    plan comes closest (the sampled and the certified minima), the same motion
    re-checked ten times as densely never comes closer than the certified figure."""
    sol, plan = good
    report = certified
    cert = report.certified
    assert report.ok and not cert.uncertified and cert.intervals == report.samples - 1
    for cls, sampled in report.clearances.items():
        lb = cert.minimum[cls]
        assert lb is not None and lb > 0.0, cls
        if sampled.distance is not None:
            assert lb <= sampled.distance + 1e-9, cls
    windows = [(c.t - 0.02, c.t + 0.02) for c in report.clearances.values()
               if c.distance is not None]
    windows += [(t0 - 0.02, t1 + 0.02) for _, _, t0, t1 in cert.where.values()]
    dense = validate_plan(sol.scenario, _densified(plan, windows), clearance=True)
    assert dense.samples > report.samples
    for cls, c in dense.clearances.items():  # (None: no pair of the class under 10 mm)
        if c.distance is not None:
            assert c.distance >= cert.minimum[cls] - 1e-9, cls


def test_validate_cli_prints_the_certified_clearance(good, certified, tmp_path, capsys,
                                                      monkeypatch):
    """validate --certify asks the validator to certify and prints a line per class (the
    report is the fixture's: the same plan, computed once)."""
    import dataclasses

    import tamp_tether.validator as validator_mod

    asked = []

    def validate(scenario, plan, file, clearance=False, certify=False, jobs=1):
        asked.append((clearance, certify))
        return dataclasses.replace(certified, clearances=None)

    monkeypatch.setattr(validator_mod, "validate_plan", validate)
    _, plan = good
    ok = tmp_path / "ok.json"
    ok.write_text(json.dumps(plan))
    capsys.readouterr()
    assert main(["validate", str(TASKS["iii"]), str(ok), "--certify"]) == 0
    assert asked == [(False, True)]
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("valid: ") and out[1].startswith("certified clearance (")
    assert [line.split(":")[0].strip() for line in out[2:]] == [
        "robot_robot", "robot_self", "robot_environment", "tool_slider", "cable"]
    assert all(" mm, " in line and " in t = " in line for line in out[2:])


def test_the_planner_s_margins_hold_at_every_sample_of_a_table_i_plan(good):
    """Task iii's plan (tms+ams, the suite's shared solve) re-checked at the
    validator's steps: per robot class the smallest distance is at least the
    scenario's margin less 1 mm (the issue's target: the timed trajectory departs a
    little from the checked moves), and the plan file says which margins were kept."""
    sol, plan = good
    margins = sol.scenario.planner.clearance.margins()
    assert plan["metrics"]["clearance_margins"] == {**margins, "capped_at_home": []}
    report = validate_plan(sol.scenario, plan, clearance=True)
    assert report.ok and report.margins == {c: m for c, m in margins.items() if m > 0}
    for cls, m in margins.items():
        got = report.clearances[cls]
        assert got.distance is None or got.distance >= m - 0.001, (cls, got)
