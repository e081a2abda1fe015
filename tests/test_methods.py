"""The methods as objects, and `check` seeing what each method's planner sees."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import WORKCELL
from tamp_tether.cli import main
from tamp_tether.errors import ScenarioError
from tamp_tether.methods import METHODS, get_method
from tamp_tether.scenario.schema import METHODS as METHOD_NAMES

# a goal the right hand reaches only with grasps that cover the cable's cone (the
# cable exit turned towards the master): graspable for the master alone, not with
# the grasps that leave the slider room
NON_ROOMY = f"""extends: {WORKCELL}
name: non_roomy
task:
  poses:
    probe: {{xyz: [0.50, -0.30, 0.935], rpy: [0, 0, 0]}}
  goals: [probe]
"""


def test_every_method_has_one_object_and_one_name():
    assert tuple(METHODS) == METHOD_NAMES
    assert get_method("tms+ams").by_assistant and not get_method("tms").has_slider
    assert get_method("cms").slider_arms == ("master.larm",)
    assert get_method("csh").straight_cable and get_method("csh").via == "air"
    with pytest.raises(ScenarioError, match="one of the methods tms\\+ams, tms, cms, csh"):
        get_method("magic", "x.yaml")


@pytest.fixture
def non_roomy(tmp_path):
    p = tmp_path / "non_roomy.yaml"
    p.write_text(NON_ROOMY)
    return p


def test_check_and_solve_agree_on_a_goal_only_non_roomy_grasps_reach(non_roomy, tmp_path,
                                                                     capsys):
    assert main(["check", str(non_roomy), "--method", "tms"]) == 0
    out = capsys.readouterr().out
    assert "as method tms sees it" in out and "probe (goal 1)" in out
    # the four-arm method (the scenario's) uses the roomy grasps only: check says so ...
    assert main(["check", str(non_roomy)]) == 1
    out = capsys.readouterr().out
    probe = out[out.index("probe (goal 1)"):]
    assert "rarm: NOT graspable" in probe and "-> PROBLEM" in probe
    # ... and solve fails there for the same reason, before any motion is planned
    plan = tmp_path / "p.json"
    assert main(["solve", str(non_roomy), "--out", str(plan)]) == 1
    doc = json.loads(plan.read_text())
    assert doc["status"] == "no_plan"
    assert "no master hand can grasp the tool at probe" in doc["reason"]


def test_the_master_problem_samples_its_grasps_as_the_planner_options_say(world):
    """TMSOptions.grasps reaches the grasp sampler (and its disk cache key): half the
    turns about the jaw axis give fewer grasps, every one of them among the default's
    (the sampler's turns at half the density are a subset of its turns at the full)."""
    from tamp_tether.gadgets.registry import scenario_gadget
    from tamp_tether.methods import master_problem
    from tamp_tether.task.grasps import GraspOptions
    from tamp_tether.task.tms import TMSOptions

    gadget = scenario_gadget(world.scenario)
    tms = get_method("tms")
    full = master_problem(tms, world, gadget).grasps
    half = master_problem(tms, world, gadget,
                          TMSOptions(grasps=GraspOptions(approach_steps=6))).grasps
    assert 0 < len(half) < len(full)
    poses = [g.T_tool_tcp for g in full]
    assert all(any(np.allclose(g.T_tool_tcp, T, atol=1e-9) for T in poses) for g in half)
