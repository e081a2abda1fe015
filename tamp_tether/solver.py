"""solve(scenario) -> Solution: the pipeline as a short chain of stages."""

from __future__ import annotations

import logging
import time
from collections import Counter
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from tamp_tether import deadline, memory
from tamp_tether.cable.ams import AMSPlanner, AssistantBudgetSpent, AssistantFailed
from tamp_tether.cable.blend import blend_transitions
from tamp_tether.cable.checks import CableChecks
from tamp_tether.cable.hold import (
    HoldFailed,
    HoldMotion,
    HoldTest,
    held_flags,
    hold_windows,
    merge_holds,
    plan_holds,
)
from tamp_tether.cable.judge import CableVerdict, judge_straight_cable
from tamp_tether.cable.lockstep import tie_free_moves
from tamp_tether.cable.slider import AMSOptions, AssistantPlan
from tamp_tether.cable.smooth import smooth_slider
from tamp_tether.cable.winding import StepCommand, plan_commands
from tamp_tether.errors import PlanningFailed, PlanningTimeout, ScenarioError, detached
from tamp_tether.gadgets.api import Gadget
from tamp_tether.gadgets.registry import scenario_gadget
from tamp_tether.methods import get_method, master_problem
from tamp_tether.scenario.schema import Scenario
from tamp_tether.task.actions import Action, Regrasp
from tamp_tether.task.placements import task_poses
from tamp_tether.task.tms import TaskPlan, TMSOptions, build_graph, plan_task
from tamp_tether.task.trajectory import Sample, walk
from tamp_tether.timing.stops import stop_costs
from tamp_tether.world.world import World, build_world

log = logging.getLogger(__name__)

#: Times the assistant's failure sends the master's planner back to avoid the
#: action where the slider got stuck. A bound on the loop, not the work budget: Alg. 1's
#: (``AMSOptions.max_samples``) usually ends a hopeless solve first. 20 until
#: 2026-12-25: random_001 and random_020 of the random suite plan after 31 and 40
#: replans (16 232 and 23 124 of Alg. 1's samples, docs/benchmark.md).
MAX_AMS_FEEDBACK = 60
#: Master plans the assistant must have failed on with the paper's slider grasps (its
#: torso at home) before Alg. 1 also tries the grasps that turn its torso: the
#: cheaper way first (every turned grasp is one more run of Alg. 1 per replan), and a
#: plan found within that many replans is the one the paper's grasps give.
TURN_TORSO_AFTER = 20
#: Master joint step between two assistant samples [rad]: finer than the cable
#: judge's, so the slider follows the tool in small moves.
AMS_SAMPLE_STEP = 0.02
#: The same where the tool stays (the master's moving arm does not hold it: a
#: handover's approach and depart, a place's release): the slider need not follow
#: it, and the slider arm's sweep between two samples keeps the cable's margin at
#: every ``AMSOptions.sweep_step`` (:meth:`CableChecks.sweep_collides`), as the
#: finer samples did. About half of Alg. 1's samples on Table I (docs/performance.md).
AMS_STILL_STEP = 0.05


@dataclass(frozen=True)
class SolveOptions:
    """Attributes:
    method: Overrides the scenario's planner.method.
    seed: Overrides the scenario's planner.seed.
    tms: Options of the master's planner.
    ams: Options of the assistant's planner (Alg. 1).
    jobs: Processes that share the work the plan does not depend on the order of
        (Alg. 1's slider grasps, each in a child process; in a job, the validator's
        checks too); 1: all in this one. The plan is the same for any number.
    """

    method: str | None = None
    seed: int | None = None
    tms: TMSOptions = field(default_factory=TMSOptions)
    ams: AMSOptions = field(default_factory=AMSOptions)
    jobs: int = 1


@dataclass(frozen=True)
class Solution:
    """Everything a plan file holds.

    Attributes:
        task: The master's plan (TMS).
        actions: The full action list (TMS actions with the gadget's inserted ones).
        assistant: Slider motion per master sample (None for master-only methods).
        holds: Tension holds (free-hand grab and let-go) of the assistant.
        slider_holds_cable: The hand holding the slider also holds the cable's
            tension (CMS: "the robot always holds the cable with one of its hands"),
            so no tension holds are needed.
        gadget_state: The gadget's state at the start (e.g. cable paid out [m]).
        commands: The gadget's motor commands at slider steps (``over_extension``).
        cable: The cable verdict (judged straight cable for TMS; AMS clearance otherwise).
        assistant_samples: Master samples Alg. 1 went through over the solve (its work:
            every slider grasp and every replan; 0 without a slider).
    """

    scenario: Scenario
    method: str
    seed: int
    status: str
    task: TaskPlan
    cable: CableVerdict
    timings: dict[str, float]
    world: World
    actions: tuple[Action, ...] = ()
    assistant: AssistantPlan | None = None
    holds: tuple[HoldMotion, ...] = ()
    feedback: int = 0
    slider_holds_cable: bool = False
    gadget_state: Any = None
    commands: tuple[StepCommand, ...] = ()
    assistant_samples: int = 0

    @property
    def n_handovers(self) -> int:
        return sum(a.kind == "handover" for a in self.actions)

    @property
    def n_regrasps(self) -> int:
        return sum(a.kind == "regrasp" for a in self.actions)

    @property
    def n_holds(self) -> int:
        return sum(a.kind == "cable_hold" for a in self.actions)


def assistant_samples(world: World, task: TaskPlan) -> list[Sample]:
    """The master's samples of ``task`` that Alg. 1 plans the slider at (and that the
    timing and the plan file follow): every :data:`AMS_SAMPLE_STEP`, every
    :data:`AMS_STILL_STEP` where the tool stays."""
    return list(walk(world, task.actions, task.q_start, task.T_tool_start, task.grasps,
                     max_step=AMS_SAMPLE_STEP, still_step=AMS_STILL_STEP))


def solve(scenario: Scenario, options: SolveOptions | None = None,
          world: World | None = None) -> Solution:
    """Plan a scenario.

    ``world``: the scenario's world, built once by the caller and reused by many
    solves (None: built here). Planning reads it and keeps nothing in it that a
    later solve would see, so a reused world gives the same plan as a new one.

    Raises:
        ScenarioError, GadgetError: bad input.
        PlanningFailed: no plan (says which goal, which action and why).
        PlanningTimeout: the wall-clock safety cap passed before a plan was found: the
            caller's (:func:`tamp_tether.deadline.time_cap`, e.g. ``solve --timeout``)
            when one is set, else the scenario's ``planner.time_limit``.
    """
    own = scenario.planner.time_limit if deadline.remaining() is None else None
    with deadline.time_cap(own):
        return _solve(scenario, options or SolveOptions(), world)


def _solve(scenario: Scenario, opt: SolveOptions, world: World | None) -> Solution:
    method = get_method(opt.method or scenario.planner.method, scenario.source)
    seed = scenario.planner.seed if opt.seed is None else opt.seed
    timings: dict[str, float] = {}
    t = time.perf_counter()
    if world is None:
        world = build_world(scenario)
    elif world.scenario is not scenario:
        raise ValueError("solve: the world was built from another scenario")
    gadget: Gadget = scenario_gadget(scenario)
    timings["world"] = time.perf_counter() - t
    if method.slider_arms and world.cable_end.arm in method.slider_arms:
        raise ScenarioError(scenario.source, "cable.hand.arm",
                            f"an arm that does not hold the slider with method {method.name} "
                            f"(held by {', '.join(method.slider_arms)})", world.cable_end.arm)
    rng = np.random.default_rng(seed)

    t = time.perf_counter()
    # every free move draws its own random numbers from this seed and its query
    tms_opt = replace(opt.tms, motion=replace(opt.tms.motion, seed=seed))
    problem = master_problem(method, world, gadget, tms_opt)
    if problem.exit_problem:
        raise PlanningFailed(f"start: {problem.exit_problem}")
    tms_opt = problem.options
    timings["grasps_placements"] = time.perf_counter() - t

    graph = build_graph(world, problem.grasps, task_poses(scenario), problem.via, rng, tms_opt,
                        problem.arms)
    try:
        return _planned(scenario, opt, world, method, seed, timings, gadget, rng, tms_opt,
                        graph)
    finally:
        graph.nodes.save()  # the node verdicts found, for the next solve of this world
        log.info("regrasp graph: %d node verdicts read from the disk cache, %d evaluated",
                 graph.nodes.hits, graph.stats.evaluated - graph.nodes.hits)


def _planned(scenario, opt, world, method, seed, timings, gadget, rng, tms_opt, graph
             ) -> Solution:
    """The plan on the master's regrasp graph: the master alone, or with the slider."""
    if not method.has_slider:  # the master alone: the cable is judged afterwards
        task = plan_task(graph, tms_opt)
        timings.update(task.timings)
        t = time.perf_counter()
        samples = walk(world, task.actions, task.q_start, task.T_tool_start, task.grasps)
        verdict = judge_straight_cable(world, gadget, list(task.actions), samples)
        timings["cable_judge"] = time.perf_counter() - t
        return Solution(scenario, method.name, seed, verdict.status, task, verdict, timings,
                        world, task.actions)
    slider_arms = list(method.slider_arms) if method.slider_arms else None
    return _solve_with_slider(scenario, world, gadget, graph, rng, replace(opt, tms=tms_opt),
                              method.name, seed, timings, slider_arms)


def _solve_with_slider(scenario, world, gadget, graph, rng, opt, method, seed, timings,
                       slider_arms) -> Solution:
    """TMS, then the slider (Alg. 1) and the gadget's policies; when the slider gets
    stuck, the master replans around the action where it did. ``slider_arms``:
    who may hold the slider (None: the assistant; its free hand holds the cable
    when the master lets go of the tool, else the slider hand holds it)."""
    checks = CableChecks(world, gadget, rng, opt.ams, slider_arms)
    ams = AMSPlanner(checks, opt.jobs)
    hold_test = HoldTest(checks)  # one for all replans: it keeps its answers by content
    by_free_hand = slider_arms is None
    timings.update({"tms_search": 0.0, "tms_motion": 0.0, "ams": 0.0, "smoothing": 0.0,
                    "holds": 0.0, "winding": 0.0})
    last: PlanningFailed | None = None
    grab_failures: Counter = Counter()  # resting node -> tension holds that failed there
    # (master plan (its edges), torso-turning grasps tried) -> where the assistant failed
    failed: dict[tuple, PlanningFailed] = {}
    for feedback in range(MAX_AMS_FEEDBACK + 1):
        deadline.check(f"the master's replan {feedback}", str(last or ""))
        try:
            task = plan_task(graph, opt.tms)
        except PlanningFailed as exc:
            if last is None or isinstance(exc, PlanningTimeout):
                raise
            # the graph ran out of ways round what the assistant could not do
            raise PlanningFailed(f"{exc}, {_after_replans(feedback, last)}") from None
        for k, v in task.timings.items():
            timings[k] += v
        turned = feedback >= TURN_TORSO_AFTER
        again = failed.get((task.edges, turned))
        if again is not None:  # the same master plan: the assistant fails the same way
            log.info("replan %d: the master's plan is one the assistant already failed on",
                     feedback)
            _route_around(graph, task, again, grab_failures, repeated=True)
            continue
        samples = assistant_samples(world, task)
        # a cable fixed to a master hand does not pull on the tool it lets go of
        tension = gadget.tension_on_release and world.cable_end.on_tool
        windows = hold_windows(task.actions) if tension and by_free_hand else []
        held = held_flags(samples, windows)
        try:
            test = hold_test.use(samples, windows) if windows else None
            plan, holds = _assistant(ams, samples, task, windows, held, test, opt, timings,
                                     turned=turned)
        except AssistantBudgetSpent as exc:
            if last is None:
                raise
            raise exc.after(_after_replans(feedback, last)) from None
        except (AssistantFailed, HoldFailed) as exc:
            # kept for its reason only: not the frames of the plan given up
            last = failed[(task.edges, turned)] = detached(exc)
            log.info("replan %d: the assistant is stuck at action %d (%s): %s (Alg. 1 has "
                     "gone through %d master samples)", feedback, exc.action,
                     task.actions[exc.action].describe(), exc, ams.evaluated)
            if isinstance(exc, AssistantFailed) and exc.sample <= 0:
                break  # stuck before the master moved: no other master plan helps
            _route_around(graph, task, exc, grab_failures)
            memory.release()  # the given-up plan's motions and Alg. 1's runs on it
            continue
        log.info("Alg. 1 went through %d master samples in all (this plan has %d)",
                 ams.evaluated, len(samples))
        t = time.perf_counter()
        holds = tie_free_moves(checks, plan, samples, holds)
        timings["holds"] += time.perf_counter() - t
        t = time.perf_counter()
        state0, commands = plan_commands(gadget, plan, _stop_costs(gadget, world, task, samples,
                                                                   plan))
        timings["winding"] = time.perf_counter() - t
        actions = tuple(merge_holds(task.actions, holds))
        clearance = plan.min_clearance
        status = "success" if clearance > 0.0 else "cable_collision"
        verdict = CableVerdict(status, (), (), clearance, len(plan.steps))
        return Solution(scenario, method, seed, status, task, verdict, timings, world, actions,
                        plan, tuple(holds), feedback,
                        slider_holds_cable=tension and not by_free_hand,
                        gadget_state=state0, commands=commands,
                        assistant_samples=ams.evaluated)
    assert last is not None
    raise PlanningFailed(f"{last} (after {feedback} replans of the master around it)")


def _after_replans(feedback: int, last: PlanningFailed) -> str:
    """What a solve that ends after replans of the master adds to the reason it ends."""
    return (f"after {feedback} replans of the master around the assistant's failures; "
            f"the last: {last}")


def _stop_costs(gadget, world: World, task: TaskPlan, samples, plan: AssistantPlan
                ) -> list[float] | None:
    """What a stop costs at each slider step, for a gadget the robots stop for
    (``over_extension`` without ``concurrent_winding``; None otherwise)."""
    if not gadget.winds_on_command or "concurrent_winding" in gadget.policies:
        return None
    return stop_costs(world.kin, task.actions, samples, plan)


def _assistant(ams: AMSPlanner, samples, task: TaskPlan, windows, held, test: HoldTest | None,
               opt: SolveOptions, timings: dict[str, float], turned: bool = False
               ) -> tuple[AssistantPlan, list[HoldMotion]]:
    """The slider motion (Alg. 1) and the tension holds; when the holds cannot be
    planned with one slider grasp, Alg. 1 goes on with the next grasp (``turned``:
    the grasps that turn the assistant's torso too).

    Raises:
        AssistantFailed: no slider grasp works (HoldFailed when the last one whose
            slider motion worked could not hold the cable)."""
    tried: frozenset[int] = frozenset()
    hold_failure: HoldFailed | None = None
    while True:
        t = time.perf_counter()
        try:
            plan = ams.plan(samples, task.q_start, held, exclude=tried, hold_ok=test,
                            turned=turned)
            plan = blend_transitions(ams.checks, plan, samples, held)
        except AssistantFailed:
            if hold_failure is not None:
                raise hold_failure from None
            raise
        finally:
            timings["ams"] += time.perf_counter() - t
        t = time.perf_counter()
        plan = smooth_slider(ams.checks, plan, samples, held)
        timings["smoothing"] += time.perf_counter() - t
        t = time.perf_counter()
        try:
            return plan, plan_holds(ams.checks, plan, samples, task.actions, windows,
                                    opt.tms.motion, test)
        except HoldFailed as exc:
            hold_failure = exc
            tried |= {plan.grasp.index}
        finally:
            timings["holds"] += time.perf_counter() - t


def _resting_node(task: TaskPlan, first: int):
    """The graph node where the master lets go of the tool at the start of the hold
    window whose first action is ``first``: a release at the node where it placed
    the tool, a regrasp from the node of its old grasp."""
    prev, node = task.edges[first]
    return prev if isinstance(task.actions[first], Regrasp) and prev is not None else node


def _route_around(graph, task: TaskPlan, exc: AssistantFailed | HoldFailed,
                  grab_failures: Counter, repeated: bool = False) -> None:
    """Send the master's next search round the action where the assistant failed:
    a second failed grab of the cable at the same resting node (reached another way,
    it failed again there) blocks that node; any other failure makes its edge dearer.
    ``repeated``: the search returned a plan the assistant already failed on (the
    trouble so far did not outweigh the other ways): the edge's trouble doubles, so
    the search leaves it within a few replans rather than one failure's cost at a
    time."""
    if exc.grab:
        node = _resting_node(task, exc.action)
        grab_failures[node] += 1
        if grab_failures[node] > 1:
            graph.blocked_nodes.add(node)
            graph.block_reasons[node] = "the assistant's free hand failed twice to grab the " \
                "cable there"
            return
    _add_trouble(graph, task.edges[exc.action], repeated)


def _add_trouble(graph, edge, repeated: bool = False) -> None:
    """Make the graph edge where the assistant failed dearer for the master's next
    search, and with the cable on the tool its handover pose too: whether the slider
    can follow there depends on where the tool is, not only on the grasps. Costs, not
    blocks: a way that failed after one path may work after another, and the master is
    never left without a plan by the assistant alone (the replans are counted)."""
    node = edge[1]
    graph.trouble[edge] += max(graph.trouble[edge], 1) if repeated else 1
    if graph.poses[node[0]].kind == "air" and graph.world.cable_end.on_tool:
        graph.trouble_at[node[0]] += max(graph.trouble_at[node[0]], 1) if repeated else 1
