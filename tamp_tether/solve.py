"""solve(scenario) -> Solution: the pipeline as a short chain of stages."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from tamp_tether.cable.judge import CableVerdict, judge_straight_cable
from tamp_tether.errors import ScenarioError
from tamp_tether.gadgets.api import Gadget
from tamp_tether.gadgets.registry import load_gadget
from tamp_tether.motion.rrt import seed_ompl
from tamp_tether.scenario.schema import Scenario
from tamp_tether.task.grasp_cache import cached_grasps
from tamp_tether.task.placements import ToolPose, handover_poses, table_placements
from tamp_tether.task.tms import TaskPlan, TMSOptions, plan_task
from tamp_tether.task.trajectory import walk
from tamp_tether.world.world import World, build_world

IMPLEMENTED_METHODS = ("tms",)


@dataclass(frozen=True)
class SolveOptions:
    """Attributes:
    method: Overrides the scenario's planner.method.
    seed: Overrides the scenario's planner.seed.
    tms: Options of the master's planner.
    """

    method: str | None = None
    seed: int | None = None
    tms: TMSOptions = field(default_factory=TMSOptions)


@dataclass(frozen=True)
class Solution:
    """Everything a plan file holds."""

    scenario: Scenario
    method: str
    seed: int
    status: str
    task: TaskPlan
    cable: CableVerdict
    timings: dict[str, float]
    world: World

    @property
    def n_handovers(self) -> int:
        return sum(a.kind == "handover" for a in self.task.actions)

    @property
    def n_regrasps(self) -> int:
        return sum(a.kind == "regrasp" for a in self.task.actions)


def _task_poses(sc: Scenario) -> list[ToolPose]:
    return [ToolPose(n, sc.tool_pose(n), "table") for n in sc.task.poses]


def solve(scenario: Scenario, options: SolveOptions | None = None) -> Solution:
    """Plan a scenario.

    Raises:
        ScenarioError, GadgetError: bad input.
        PlanningFailed: no plan (says which goal, which action and why).
    """
    opt = options or SolveOptions()
    method = opt.method or scenario.planner.method
    seed = scenario.planner.seed if opt.seed is None else opt.seed
    if method not in IMPLEMENTED_METHODS:
        raise ScenarioError(scenario.source, "planner.method",
                            f"an implemented method (one of: {', '.join(IMPLEMENTED_METHODS)})",
                            repr(method))
    timings: dict[str, float] = {}
    t = time.perf_counter()
    world = build_world(scenario)
    gadget: Gadget = load_gadget(scenario.gadget.type, dict(scenario.gadget.params),
                                 scenario.source)
    timings["world"] = time.perf_counter() - t
    seed_ompl(seed)
    rng = np.random.default_rng(seed)

    t = time.perf_counter()
    grasps = cached_grasps(world, "master.rarm")
    spec = scenario.planner.regrasp
    via = table_placements(world, spec) + handover_poses(spec)
    timings["grasps_placements"] = time.perf_counter() - t

    task = plan_task(world, grasps, _task_poses(scenario), via, rng, opt.tms)
    timings.update(task.timings)

    t = time.perf_counter()
    samples = walk(world, task.actions, task.q_start, task.T_tool_start, task.grasps)
    verdict = judge_straight_cable(world, gadget, list(task.actions), samples)
    timings["cable_judge"] = time.perf_counter() - t
    return Solution(scenario, method, seed, verdict.status, task, verdict, timings, world)
