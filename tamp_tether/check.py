"""`tamp-tether check`: which master hand can grasp the tool at each task pose.

For every named pose in the task (start, then goals), for each master arm the
method may use, every grasp the method may use is tried (with the assistant: the
grasps that leave the cable room, and the carry limits as the node test, as in
the planner's regrasp graph; ``tamp_tether.methods``): IK at the grasp, at the
pre-grasp (backed off along the approach axis) and at the lift, each
collision-free with the tool resting there; and then, as the planner grounds a
pick, the straight approach from the pre-grasp to the grasp and the lift, for the
passing grasps in turn until one works (a hand whose passing grasps all fail
their lines, by a joint jump, no IK on the way or a collision, cannot grasp the
tool there). The tool at
each pose is also checked: it must rest on the table or on an obstacle (a block to
stack on: lowest point at its top, its footprint inside that top's edges) and
collide with nothing while the robots are at home. The gadget and its parameters
are validated first, as ``solve`` validates them.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from tamp_tether.gadgets.registry import scenario_gadget
from tamp_tether.geometry import Mat4, hull_2d
from tamp_tether.methods import get_method, master_problem
from tamp_tether.task.grasps import Grasp
from tamp_tether.task.ground import Grounder
from tamp_tether.task.placements import task_poses
from tamp_tether.task.regrasp import NodeReach
from tamp_tether.task.tms import build_graph
from tamp_tether.world.collision import Contact, Scene
from tamp_tether.world.shapes import solid_from_shape
from tamp_tether.world.world import World


@dataclass(frozen=True)
class CheckOptions:
    """Attributes:
    rest_tolerance: Allowed gap or penetration between the tool and what it rests on [m].
    method: The planning method whose view of the master is checked (None: the
        scenario's ``planner.method``).
    """

    rest_tolerance: float = 2e-3
    method: str | None = None


@dataclass(frozen=True)
class HandReport:
    """Attributes:
    arm: e.g. ``master.rarm``.
    feasible: Grasps that pass the node test, with their IK solutions.
    tried: Grasps tried.
    failures: Why the others failed (reason -> count), e.g. ``no IK at grasp``.
    line_failures: Why the feasible grasps tried before one whose approach and lift
        lines work failed them (reason -> count); all of them when none works.
    lines_ok: Some feasible grasp's approach and lift lines work.
    """

    arm: str
    feasible: tuple[tuple[Grasp, NodeReach], ...]
    tried: int
    failures: dict[str, int]
    line_failures: dict[str, int] = field(default_factory=dict)
    lines_ok: bool = True

    @property
    def reachable(self) -> bool:
        return bool(self.feasible) and self.lines_ok


@dataclass(frozen=True)
class PoseReport:
    """Attributes:
    name: Pose name; role: ``start`` or ``goal N``.
    T_world_tool: The pose.
    rest_problem: Why the tool does not rest on the table there ("" if it does).
    contacts: What the resting tool collides with (robots at home).
    hands: One report per master arm.
    """

    name: str
    role: str
    T_world_tool: Mat4
    rest_problem: str
    contacts: tuple[Contact, ...]
    hands: tuple[HandReport, ...]

    @property
    def ok(self) -> bool:
        return not self.rest_problem and not self.contacts and any(h.reachable
                                                                      for h in self.hands)

    def reachable_arms(self) -> list[str]:
        return [h.arm for h in self.hands if h.reachable]


@dataclass(frozen=True)
class CheckReport:
    """Attributes:
    cable_problem: Why the cable's hand (a cable fixed to a master end effector)
        cannot start moving from home ("" if it can, or the cable is on the tool).
    method: The method whose grasps and node tests were used."""

    scenario: str
    poses: tuple[PoseReport, ...] = field(default_factory=tuple)
    cable_problem: str = ""
    method: str = ""

    @property
    def ok(self) -> bool:
        return all(p.ok for p in self.poses) and not self.cable_problem


def _supports(world: World) -> list[tuple[str, float, tuple[float, float],
                                          tuple[float, float]]]:
    """What a tool may rest on: (name, top height, x range, y range of the top)."""
    t = world.table
    out = [("the table top", t.top, t.x_range, t.y_range)]
    for i, s in enumerate(world.scenario.workcell.obstacles):
        p = solid_from_shape(s, f"obstacle {i}").hull_points
        if len(p):
            top = float(p[:, 2].max())
            rim = p[p[:, 2] > top - 1e-6]  # the points of its top (a box's top face)
            out.append((f"the top of {s.name or f'obstacle {i}'}", top,
                        (float(rim[:, 0].min()), float(rim[:, 0].max())),
                        (float(rim[:, 1].min()), float(rim[:, 1].max()))))
    return out


def _rest_problem(world: World, T_world_tool: Mat4, tol: float) -> str:
    pts = (T_world_tool[:3, :3] @ world.tool.hull_points.T).T + T_world_tool[:3, 3]
    low = float(pts[:, 2].min())
    foot = pts[pts[:, 2] < low + tol]
    supports = _supports(world)
    # the support nearest below (or just above) the tool's lowest point
    name, top, (x0, x1), (y0, y1) = min(supports, key=lambda s: abs(low - s[1]))
    gap = low - top
    if abs(gap) > tol + 1e-9:
        side = "above" if gap > 0 else "below"
        return f"lowest tool point {abs(gap) * 1000:.1f} mm {side} {name}"
    if not (x0 <= foot[:, 0].min() and foot[:, 0].max() <= x1 and y0 <= foot[:, 1].min()
            and foot[:, 1].max() <= y1):
        return f"tool not inside the edges of {name}"
    com = T_world_tool[:3, :3] @ world.tool.com + T_world_tool[:3, 3]
    if not _inside_hull(com[:2], foot[:, :2]):
        return f"the tool's centre of mass is not over its footprint on {name}"
    return ""


def _inside_hull(p: np.ndarray, pts: np.ndarray) -> bool:
    """Whether the 2-D point p lies in the convex hull of pts."""
    hull = hull_2d(pts)
    if len(hull) < 3:
        return False
    return all((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= -1e-12
               for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True))


def check_scenario(world: World, options: CheckOptions | None = None) -> CheckReport:
    """Reachability and collision report for every pose of the task.

    Grasp feasibility is the regrasp graph's node test (IK at grasp, pre-grasp and
    lift, each collision-free), so `check` says exactly what the planner will see.

    Raises:
        GadgetError, ScenarioError: the scenario's gadget or one of its parameters is
            bad: the gadget is loaded and validated first, by the call ``solve`` makes.
    """
    opt = options or CheckOptions()
    sc = world.scenario
    gadget = scenario_gadget(sc)  # bad input for check exactly when it is for solve
    method = get_method(opt.method or sc.planner.method, sc.source)
    # the master's graph exactly as solve builds it for this method: its grasps (the
    # roomy ones with the assistant), its arms, its node test (the carry limits)
    problem = master_problem(method, world, gadget)
    rng = np.random.default_rng(sc.planner.seed)
    arms = problem.arms or world.arms_of("master")
    grasps = problem.grasps
    graph = build_graph(world, grasps, task_poses(sc), [], rng, problem.options, arms)
    grounder = Grounder(graph, problem.options.motion, problem.options.carry)
    roles: dict[str, str] = {sc.task.start: "start"}
    for i, g in enumerate(sc.task.goals):
        roles[g] = (roles[g] + ", " if g in roles else "") + f"goal {i + 1}"
    reports = []
    for name, role in roles.items():
        T = sc.tool_pose(name)
        rest = _rest_problem(world, T, opt.rest_tolerance)
        contacts = tuple(world.collision.contacts(world.home, Scene(tool=T, tool_resting=True)))
        hands = []
        for arm in arms:
            feasible, why = [], Counter()
            for g in grasps:
                r = graph.reach((name, g.index, arm))
                if r is not None:
                    feasible.append((g, r))
                else:
                    why[graph.failure((name, g.index, arm))] += 1
            lines, ok = Counter(), False
            for g, _ in feasible:  # as a pick grounds them, until one works
                why_line = grounder.own_lines((name, g.index, arm), world.home)
                if not why_line:
                    ok = True
                    break
                lines[why_line] += 1
            hands.append(HandReport(arm, tuple(feasible), len(grasps), dict(why),
                                    dict(lines), ok))
        reports.append(PoseReport(name, role, T, rest, contacts, tuple(hands)))
    return CheckReport(sc.source, tuple(reports), problem.exit_problem, method.name)


def format_report(report: CheckReport) -> str:
    """The text `tamp-tether check` prints."""
    lines = [f"scenario: {report.scenario} (as method {report.method} sees it)"]
    for p in report.poses:
        xyz = ", ".join(f"{v:.3f}" for v in p.T_world_tool[:3, 3])
        lines.append(f"{p.name} ({p.role}) at [{xyz}] m:")
        for h in p.hands:
            side = h.arm.split(".")[1]
            if h.reachable:
                lines.append(f"  {side}: graspable ({len(h.feasible)}/{h.tried} grasps)")
            elif h.feasible:
                top = ", ".join(f"{r}: {n}" for r, n in sorted(h.line_failures.items(),
                                                              key=lambda kv: -kv[1]))
                lines.append(f"  {side}: NOT graspable ({len(h.feasible)}/{h.tried} grasps "
                             f"pass the node test, and every one fails its straight lines: "
                             f"{top})")
            else:
                top = ", ".join(f"{r}: {n}" for r, n in sorted(h.failures.items(),
                                                              key=lambda kv: -kv[1]))
                lines.append(f"  {side}: NOT graspable ({top})")
        if p.rest_problem:
            lines.append(f"  tool: does not rest on anything: {p.rest_problem}")
        for c in p.contacts:
            lines.append(f"  tool: COLLIDES {c}")
        verdict = "ok" if p.ok else "PROBLEM"
        arms = ", ".join(a.split(".")[1] for a in p.reachable_arms()) or "none"
        lines.append(f"  -> {verdict}: graspable by {arms}")
    if report.cable_problem:
        lines.append(f"cable: PROBLEM: {report.cable_problem}")
    lines.append("check: all poses fine" if report.ok else "check: problems found")
    return "\n".join(lines)
