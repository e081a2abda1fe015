"""The one-robot baselines of the paper's comparison: CMS and CSH."""

import pytest

from conftest import WORKCELL
from tamp_tether.export.planfile import plan_to_dict
from tamp_tether.methods import CMS
from tamp_tether.scenario import load_scenario
from tamp_tether.solver import SolveOptions, solve
from tamp_tether.task.actions import Handover, Place, Regrasp, Release
from tamp_tether.timing.schedule import time_plan
from tamp_tether.validator import validate_plan

pytestmark = pytest.mark.slow
CMS_SLIDER_ARM, CMS_TOOL_ARM = CMS.slider_arms[0], CMS.tool_arms[0]


def _scenario(tmp_path, name, goals):
    p = tmp_path / f"{name}.yaml"
    p.write_text(f"extends: {WORKCELL}\nname: {name}\ntask: {{goals: [{', '.join(goals)}]}}\n")
    return load_scenario(p)


def test_cms_moves_the_slider_with_its_own_left_hand(cms_goal1):
    sc, sol = cms_goal1  # solved in the suite's background worker
    assert sol.method == "cms" and sol.status == "success"
    assert sol.assistant.grasp.arm == CMS_SLIDER_ARM and sol.assistant.free_arm is None
    assert sol.slider_holds_cable and sol.n_holds == 0
    assert not any(isinstance(a, (Handover, Regrasp)) and a.to_arm != CMS_TOOL_ARM
                   for a in sol.actions)
    assert {s.arm for a in sol.actions for s in a.segments} == {CMS_TOOL_ARM}
    plan = plan_to_dict(sol, time_plan(sol))
    assert plan["assistant"]["slider_arm"] == CMS_SLIDER_ARM
    report = validate_plan(sc, plan)
    assert report.ok, report.summary()


def test_cms_cannot_reach_a_left_goal(tmp_path):
    from tamp_tether.errors import PlanningFailed

    sc = _scenario(tmp_path, "cms4", ["goal4"])
    with pytest.raises(PlanningFailed, match="goal4"):
        solve(sc, SolveOptions(method="cms"))


def test_csh_never_lets_go_and_keeps_the_straight_cable_clear(tmp_path):
    sc = _scenario(tmp_path, "csh12", ["goal1", "goal2"])
    sol = solve(sc, SolveOptions(method="csh"))
    assert sol.status == "success", sol.cable.summary()
    assert not any(isinstance(a, (Release, Regrasp)) for a in sol.actions)
    assert [a.at for a in sol.actions if isinstance(a, Place)] == ["goal1", "goal2"]
    assert sol.cable.min_clearance > 0 and not sol.cable.releases_under_tension
    report = validate_plan(sc, plan_to_dict(sol, time_plan(sol)))
    assert report.ok, report.summary()
