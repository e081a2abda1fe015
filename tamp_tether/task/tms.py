"""The tool manipulation sequence (TMS) of the master robot: goal by goal, search
the regrasp graph, ground the node path into motion, and repair lazily when a
motion fails (the failing edge is removed and the search runs again)."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from tamp_tether import deadline
from tamp_tether.errors import PlanningFailed
from tamp_tether.geometry import Mat4
from tamp_tether.motion.rrt import MotionOptions
from tamp_tether.task.actions import Action, SymbolicState, apply_all
from tamp_tether.task.grasps import Grasp, GraspOptions
from tamp_tether.task.ground import CarryLimits, Grounder, GroundingFailed, carry_test
from tamp_tether.task.placements import ToolPose
from tamp_tether.task.regrasp import GraphOptions, Node, NoPath, RegraspGraph
from tamp_tether.world.world import World

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TMSOptions:
    """Attributes:
    max_repairs: Failed motions tolerated per goal before giving up.
    carry: Limits on the carried tool (None: the cable is ignored, as in the
        paper's TMS baseline); the four-arm method sets them so the cable can go
        up and the assistant can follow.
    graph: Regrasp graph options; motion: free-move options.
    grasps: The density of the master's grasp samples (the default is the planner's).
    hold_at_goals: The tool is placed at each goal but not let go (the CSH
        baseline: no placement under tension); the next goal starts from that grasp.
    node_cache: Keep the regrasp graph's node verdicts on disk
        (:mod:`tamp_tether.task.node_cache`; the plan is the same either way).
    """

    max_repairs: int = 30
    hold_at_goals: bool = False
    node_cache: bool = True
    carry: CarryLimits | None = None
    graph: GraphOptions = field(default_factory=GraphOptions)
    motion: MotionOptions = field(default_factory=MotionOptions)
    grasps: GraspOptions = field(default_factory=GraspOptions)


@dataclass(frozen=True)
class TaskPlan:
    """The master's plan.

    Attributes:
        actions: Grounded actions in order.
        edges: The regrasp-graph edge each action comes from.
        goal_starts: Index of the first action of each goal.
        q_start: Configuration at the start (home).
        T_tool_start: Tool pose at the start.
        grasps: The grasp list the actions' grasp indices refer to.
        timings: Seconds per phase (search, grounding).
        nodes_evaluated: Regrasp-graph nodes evaluated (IK + collision).
        repairs: Motions that failed and were routed around.
    """

    actions: tuple[Action, ...]
    edges: tuple[tuple[Node | None, Node], ...]
    goal_starts: tuple[int, ...]
    q_start: NDArray[np.float64]
    T_tool_start: Mat4
    grasps: tuple[Grasp, ...]
    timings: dict[str, float]
    nodes_evaluated: int
    repairs: int


def build_graph(world: World, grasps: list[Grasp], named: list[ToolPose],
                via: list[ToolPose], rng: np.random.Generator,
                options: TMSOptions | None = None,
                arms: list[str] | None = None) -> RegraspGraph:
    """The master's regrasp graph over the task poses and the intermediate ones, for
    the master arms that may hold the tool (default: both); with carry limits, nodes
    must keep them too (a node that breaks them cannot be carried to or from). Its
    node verdicts are cached on disk unless ``options.node_cache`` is off."""
    opt = options or TMSOptions()
    test = carry_test(world, opt.carry) if opt.carry is not None else None
    return RegraspGraph(world, grasps, [*named, *via], arms or world.arms_of("master"), rng,
                        opt.graph, test,
                        cache_setting=repr(opt.carry) if opt.node_cache else None)


def plan_task(graph: RegraspGraph, options: TMSOptions | None = None) -> TaskPlan:
    """Plan the master's actions through the scenario's goals on ``graph`` (edges and
    nodes blocked in it, by failed motions or by a later stage, are avoided).

    Raises:
        PlanningFailed: naming the goal, the action and why.
    """
    opt = options or TMSOptions()
    world = graph.world
    sc = world.scenario
    grounder = Grounder(graph, opt.motion, opt.carry)
    via_names = [n for n in graph.poses if n not in sc.task.poses]
    q = world.home
    actions: list[Action] = []
    edges: list = []
    starts: list[int] = []
    t_search = t_ground = 0.0
    repairs = 0
    cur = sc.task.start
    held = None  # the node the tool is held at when goals are not let go
    for gi, goal in enumerate(sc.task.goals):
        where = f"goal {gi + 1} ({goal})"
        for _attempt in range(opt.max_repairs + 1):
            deadline.check(f"the master's plan for {where}")
            t0 = time.perf_counter()
            try:
                steps = graph.search(cur, goal, via_names, held)
            except NoPath as exc:
                raise PlanningFailed(f"{where}: {exc.why}") from None
            finally:
                t_search += time.perf_counter() - t0
            t0 = time.perf_counter()
            try:
                new, new_edges, q_end = _ground(grounder, steps, q, opt)
            except GroundingFailed as exc:
                prev, node = exc.edge
                log.info("%s: %s failed (%s); repairing", where, exc.what, exc.why)
                if prev is None or exc.node is not None:
                    at = node if exc.node is None else exc.node
                    graph.blocked_nodes.add(at)
                    graph.block_reasons[at] = f"{exc.what} failed: {exc.why}"
                else:
                    graph.blocked.add((prev, node))
                repairs += 1
                last_failure = exc
                continue
            finally:
                t_ground += time.perf_counter() - t0
            starts.append(len(actions))
            actions.extend(_own(new))
            edges.extend(new_edges)
            q = q_end
            held = steps[-1].node if opt.hold_at_goals else None
            break
        else:
            raise PlanningFailed(f"{where}: every candidate sequence failed in motion planning; "
                                 f"last: {last_failure}")
        cur = goal
    apply_all(SymbolicState(tool_at=sc.task.start), actions)
    return TaskPlan(tuple(actions), tuple(edges), tuple(starts), world.home,
                    sc.tool_pose(sc.task.start), tuple(graph.grasps),
                    {"tms_search": t_search, "tms_motion": t_ground},
                    graph.stats.evaluated, repairs)


def _own(actions) -> list[Action]:
    """The actions as objects of their own, their segments too (the paths stay shared,
    read-only): the later stages tell actions and segments apart by identity (the
    timing, the plan file's events, the tied free-hand moves), and a task that goes
    the same leg twice from the same configuration gets the memo's objects twice."""
    return [replace(a, segments=tuple(replace(s) for s in a.segments)) for a in actions]


def _ground(grounder: Grounder, steps: list, q: NDArray[np.float64], opt: TMSOptions):
    """The grounded motions of one goal's node path from ``q``, memoised on the graph
    across the replans of one solve: every query's random numbers come from the query
    (:func:`tamp_tether.motion.rrt.query_seed`), so the same path from the same
    configuration grounds to the same motions. Failures are not kept (their edge is
    blocked, so the search does not return the path)."""
    key = (tuple(steps), q.tobytes(), opt.hold_at_goals, opt.motion, opt.carry)
    hit = grounder.g.grounded.get(key)
    if hit is None:
        actions, edges, q_end = grounder.ground(steps, q, not opt.hold_at_goals)
        for a in actions:  # shared by the plans of later replans: read-only
            for seg in a.segments:
                seg.path.flags.writeable = False
        q_end.flags.writeable = False
        hit = grounder.g.grounded[key] = (tuple(actions), tuple(edges), q_end)
    return hit
