"""Grounding: turn a node path of the regrasp graph into typed actions with
joint-space motion segments.

Per action (arm moves in order, the other arms wait):

- Pick: free move to the pre-grasp, approach, (close).
- Transfer: lift the tool off the table (when it rests), carry it (OMPL, tool
  attached) to the next lift pose, or to the grasp configuration of a handover pose.
- Place: lower the tool onto the table (still held).
- Release: (open), depart to the pre-grasp.
- Regrasp: (open), depart; the releasing arm goes home if another arm takes
  over; the taking arm moves to its pre-grasp and approaches, (close).
- Handover: the taking arm moves to its pre-grasp and approaches (both hold),
  the giving arm departs and goes home.

A motion that cannot be planned raises :class:`GroundingFailed` naming the edge,
so the search can drop it and try again (lazy repair).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tamp_tether.errors import PlanningFailed
from tamp_tether.geometry import inv
from tamp_tether.motion.cartesian import CartesianFailed, CartesianOptions, cartesian_line
from tamp_tether.motion.rrt import MotionFailed, MotionOptions, plan_free_move
from tamp_tether.task.actions import (
    Action,
    Handover,
    Pick,
    Place,
    Regrasp,
    Release,
    Segment,
    Transfer,
)
from tamp_tether.task.regrasp import Node, RegraspGraph, Step
from tamp_tether.world.collision import Attached, Scene
from tamp_tether.world.world import World


class GroundingFailed(PlanningFailed):
    """Attributes: edge (from node, to node) whose motion failed; what; why; node: the
    node at fault when the failure is one of the node alone (None: of the edge)."""

    def __init__(self, edge: tuple[Node | None, Node], what: str, why: str,
                 node: Node | None = None) -> None:
        super().__init__(f"{what}: {why}")
        self.edge, self.what, self.why, self.node = edge, what, why, node


@dataclass
class _Cursor:
    """Where the robots are while grounding (advanced segment by segment)."""

    q: NDArray[np.float64]

    def move(self, idx: NDArray[np.int64], q_arm: NDArray[np.float64]) -> None:
        """The arm with joints ``idx`` has moved to ``q_arm`` (a new array: the old one
        may be shared)."""
        self.q = self.q.copy()
        self.q[idx] = q_arm


log = logging.getLogger(__name__)

#: Cartesian carries: coarser steps than the approach lines (the tool is in the air).
CARRY_LINE = CartesianOptions(step=0.02, rot_step=0.05, max_joint_step=0.3)


@dataclass(frozen=True)
class CarryLimits:
    """Limits on the tool while the master carries it (path constraints of OMPL).

    Attributes:
        max_exit_tilt: Largest angle [rad] between the cable exit axis and the
            allowed exit directions: the vertical, and with ``assist_lean`` the arc
            of directions from the vertical down towards the assistant.
        table_margin: The tool origin stays over the table top, this far inside its
            edges [m] (None: anywhere).
        extra: A further test ``extra(q, T_world_tool, arm)`` of every carried
            configuration (the CSH baseline: the straight cable touches nothing).
        assist_lean: How far [rad] from the vertical towards the assistant the exit of
            a cable on the tool may lean (0: upright only). A cable leaving towards the
            assistant is where its slider is: the tool can be handed over with its top
            turned to the assistant and both master hands behind it.
    """

    max_exit_tilt: float
    table_margin: float | None = None
    extra: Callable[[NDArray[np.float64], NDArray[np.float64], str], bool] | None = None
    assist_lean: float = 0.0


#: For the four-arm method: the exit within 20 deg of the vertical or of a lean of up
#: to 90 deg towards the assistant in intermediate poses and carries of the master,
#: and the carried tool 10 cm inside the table's edges (where the assistant reaches).
CABLE_CARRY = CarryLimits(max_exit_tilt=math.radians(20), table_margin=0.10,
                          assist_lean=math.radians(90))


def exit_off_limits(z: NDArray[np.float64], toward: NDArray[np.float64], lean: float) -> float:
    """Angle [rad] from the unit exit axis ``z`` to the nearest allowed direction: the
    arc from the vertical, leaning up to ``lean`` towards the horizontal unit vector
    ``toward`` (the nearest point of a great-circle arc: ``z``'s projection on the
    arc's plane, clamped to its ends)."""
    up = float(z[2])
    if lean <= 0.0:
        return math.acos(max(-1.0, min(1.0, up)))
    b = min(max(math.atan2(float(z @ toward), up), 0.0), lean)
    v = math.sin(b) * toward + math.cos(b) * np.array([0.0, 0.0, 1.0])
    return math.acos(max(-1.0, min(1.0, float(z @ v))))


def carry_test(world: World, lim: CarryLimits):
    """The carry limits at one configuration: ``why(q, T_world_tool, arm)`` is "" when
    the arm may carry the tool there, else what it breaks. The OMPL carries use it as
    their path constraint, the regrasp graph on every node (a node that breaks it
    cannot be carried to or from)."""
    end = world.cable_end
    t, m, extra = world.table, lim.table_margin, lim.extra
    # a cable on a hand keeps its exit upright: only a tool's cable leans to the assistant
    lean = lim.assist_lean if end.on_tool else 0.0
    toward = world.toward_assistant()

    def why(q: NDArray[np.float64], T_world_tool: NDArray[np.float64], arm: str) -> str:
        # the exit of a cable on the tool, or on this hand (a cable on the other hand is
        # not this carry's business)
        if (end.on_tool or end.arm == arm) and exit_off_limits(
                world.attach_frame(q, T_world_tool)[:3, 2], toward, lean) > lim.max_exit_tilt:
            return "cable exit tilted"
        if m is not None:
            p = T_world_tool[:3, 3]
            if not (t.x_range[0] + m <= p[0] <= t.x_range[1] - m
                    and t.y_range[0] + m <= p[1] <= t.y_range[1] - m):
                return "tool off the table"
        if extra is not None and not extra(q, T_world_tool, arm):
            return "straight cable blocked"
        return ""

    return why


#: Joint tolerance [rad] within which a carry grounded one way ends where the one asked
#: for the other way starts (a straight line may end that close to a node's own joints).
CARRY_BACK_TOL = 1e-6


class Grounder:
    def __init__(self, graph: RegraspGraph, motion: MotionOptions | None = None,
                 carry: CarryLimits | None = None) -> None:
        self.g = graph
        self.w = graph.world
        self.motion = motion or MotionOptions()
        self.carry = carry

    def _carry_constraint(self, node: Node):
        """Path constraint of a carry with ``node``'s grasp (None: no limits)."""
        if self.carry is None:
            return None
        arm = node[2]
        T_tcp_tool = inv(self.g.grasps[node[1]].T_tool_tcp)
        test = carry_test(self.w, self.carry)
        kin = self.w.kin

        def ok(q: NDArray[np.float64]) -> bool:
            return not test(q, kin.tcp_pose(q, arm) @ T_tcp_tool, arm)

        return ok

    # --- segment helpers --------------------------------------------------------
    def _free(self, cur: _Cursor, arm: str, q_target: NDArray[np.float64], scene: Scene,
              kind: str, holding: frozenset[str], edge, what: str,
              constraint=None) -> Segment:
        idx = self.w.kin.arms[arm].q_index
        if constraint is None and self.carry is not None and self.w.cable_end.arm == arm:
            # a cable on this hand: its exit stays upright in every move, carrying or not
            test = carry_test(self.w, CarryLimits(self.carry.max_exit_tilt))
            T_any = np.eye(4)  # the exit of a cable on the hand does not depend on the tool

            def constraint(q: NDArray[np.float64]) -> bool:
                return not test(q, T_any, arm)
        try:
            path = plan_free_move(self.w, cur.q, arm, q_target[idx], scene, self.motion,
                                  constraint)
        except MotionFailed as exc:
            raise GroundingFailed(edge, what, exc.why) from None
        cur.move(idx, path[-1])
        return Segment(kind, arm, path, holding)

    def _line(self, cur: _Cursor, arm: str, q_target: NDArray[np.float64], scene: Scene,
              kind: str, holding: frozenset[str], edge, what: str, at: Node) -> Segment:
        """A straight TCP line between two of node ``at``'s configurations (pre-grasp,
        grasp, lift). The arm's joints along it depend on ``at`` alone, so a line that
        fails by its own kinematics (a joint jump, no IK), not by a collision with
        whatever else is where, fails whichever way the node is reached: the failure
        names the node (when the arm is at one of the node's own configurations: a
        Cartesian carry may end on another IK branch)."""
        T_end = self.w.kin.tcp_pose(q_target, arm)
        try:
            path = cartesian_line(self.w, cur.q, arm, T_end, scene)
        except CartesianFailed as exc:
            own = not exc.why.startswith("collision") and self._at_node(cur.q, arm, at)
            raise GroundingFailed(edge, what, str(exc), at if own else None) from None
        idx = self.w.kin.arms[arm].q_index
        cur.move(idx, path[-1])
        return Segment(kind, arm, path, holding)

    def _at_node(self, q: NDArray[np.float64], arm: str, node: Node) -> bool:
        r = self.g.reach(node)
        idx = self.w.kin.arms[arm].q_index
        return r is not None and any(
            c is not None and np.allclose(q[idx], c[idx], rtol=0.0, atol=1e-9)
            for c in (r.q_pre, r.q_grasp, r.q_lift))

    def _carry(self, cur: _Cursor, node: Node, target: NDArray[np.float64], edge) -> Segment:
        """Carry the tool to ``target``. With carry limits, first as one Cartesian move
        (the tool turns about a fixed axis: upright stays upright), then by OMPL under
        the limits; without, by OMPL."""
        arm = node[2]
        what = f"transfer to {node[0]} with {arm}"
        scene = self._carried(node)
        constraint = self._carry_constraint(node)
        idx = self.w.kin.arms[arm].q_index
        q_end = cur.q.copy()
        q_end[idx] = target[idx]
        q_start = cur.q.copy()
        seg = None
        if constraint is not None:
            T_end = self.w.kin.tcp_pose(target, arm)
            try:
                path = cartesian_line(self.w, cur.q, arm, T_end, scene, CARRY_LINE,
                                      constraint=constraint)
            except CartesianFailed as exc:
                log.info("%s: Cartesian carry failed (%s); trying OMPL", what, exc)
            else:
                cur.move(idx, path[-1])
                seg = Segment("carry", arm, path, frozenset({arm}))
        if seg is None:
            try:
                seg = self._free(cur, arm, target, scene, "carry", frozenset({arm}), edge,
                                 what, constraint)
            except GroundingFailed:
                back = self._carried_back(arm, node[1], q_start, q_end)
                if back is None:
                    raise
                # the same carry the other way round, grounded earlier in this solve: the
                # same grasp, limits and other joints, so its path backwards is one too
                log.info("%s: planning failed; the carry grounded the other way, backwards",
                         what)
                path = np.array(back[::-1])
                path[0] = q_start[idx]  # (the ends agree within CARRY_BACK_TOL)
                path[-1] = target[idx]
                cur.move(idx, path[-1])
                seg = Segment("carry", arm, path, frozenset({arm}))
        self.g.carries.setdefault((arm, node[1]), []).append((q_start, cur.q.copy(), seg.path))
        return seg

    def _carried_back(self, arm: str, grasp: int, q_start: NDArray[np.float64],
                      q_end: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The path of a carry grounded earlier in this solve from (about) ``q_end`` to
        (about) ``q_start`` with the same arm and grasp, every other joint the same."""
        for a, b, path in self.g.carries.get((arm, grasp), ()):
            if (np.allclose(a, q_end, rtol=0.0, atol=CARRY_BACK_TOL)
                    and np.allclose(b, q_start, rtol=0.0, atol=CARRY_BACK_TOL)):
                return path
        return None

    def _carried(self, node: Node) -> Scene:
        g = self.g.grasps[node[1]]
        return Scene(tool=Attached(node[2], inv(g.T_tool_tcp)))

    def _resting(self, node: Node, holders: frozenset[str] = frozenset()) -> Scene:
        return Scene(tool=self.g.poses[node[0]].T_world_tool, tool_resting=True,
                     tool_holders=holders)

    # --- actions -------------------------------------------------------------------
    def pick(self, cur: _Cursor, node: Node, edge) -> list[Segment]:
        r = self.g.reach(node)
        assert r is not None
        arm = node[2]
        where = f"pick at {node[0]} with {arm}"
        return [
            self._free(cur, arm, r.q_pre, self._resting(node), "free", frozenset(), edge,
                       f"{where}: move to pre-grasp"),
            self._line(cur, arm, r.q_grasp, self._resting(node, frozenset({arm})), "approach",
                       frozenset(), edge, f"{where}: approach", node),
        ]

    def _others_home(self, cur: _Cursor, node: Node, edge) -> list[Segment]:
        """The graph's other arms back home before ``node``'s arm picks the tool where
        it rests, each that is elsewhere: the graph's node tests put them there, and the
        arm that let go of the tool at the last goal is still beside it (its hand
        where this arm's is going)."""
        out = []
        home = self.w.home
        for arm in self.g.arms:
            idx = self.w.kin.arms[arm].q_index
            if arm == node[2] or np.allclose(cur.q[idx], home[idx], rtol=0.0, atol=1e-9):
                continue
            out.append(self._free(cur, arm, home, self._resting(node), "free", frozenset(),
                                  edge, f"pick at {node[0]} with {node[2]}: {arm} home"))
        return out

    def _held_line(self, cur: _Cursor, node: Node, q_target: NDArray[np.float64], kind: str,
                   edge, what: str) -> Segment:
        """Straight TCP line with the tool in the hand, near the table (contact allowed)."""
        arm = node[2]
        scene = Scene(tool=Attached(arm, inv(self.g.grasps[node[1]].T_tool_tcp)),
                      tool_resting=True)
        return self._line(cur, arm, q_target, scene, kind, frozenset({arm}), edge, what, node)

    def lift(self, cur: _Cursor, node: Node, edge) -> Segment:
        r = self.g.reach(node)
        assert r is not None and r.q_lift is not None
        return self._held_line(cur, node, r.q_lift, "lift", edge,
                               f"lift at {node[0]} with {node[2]}")

    def lower(self, cur: _Cursor, node: Node, edge, what: str) -> Segment:
        r = self.g.reach(node)
        assert r is not None
        return self._held_line(cur, node, r.q_grasp, "lower", edge, f"{what}: lower")

    def depart(self, cur: _Cursor, node: Node, edge, what: str) -> Segment:
        r = self.g.reach(node)
        assert r is not None
        return self._line(cur, node[2], r.q_pre, self._resting(node), "depart", frozenset(),
                          edge, f"{what}: depart", node)

    def own_lines(self, node: Node, q: NDArray[np.float64]) -> str:
        """Why the straight lines of the resting node ``node`` itself fail ("" if they do
        not): the approach from its pre-grasp to its grasp and, when it has one, the
        lift, as a pick and lift grounds them, with the other joints at ``q``. What
        ``check`` tests beyond the graph's node test (IK and collisions at the three
        configurations): the planner tries these lines only when it grounds an edge."""
        r = self.g.reach(node)
        assert r is not None
        arm = node[2]
        idx = self.w.kin.arms[arm].q_index
        cur = _Cursor(np.array(q, dtype=float, copy=True))
        cur.q[idx] = r.q_pre[idx]
        edge = (None, node)
        try:
            self._line(cur, arm, r.q_grasp, self._resting(node, frozenset({arm})), "approach",
                       frozenset(), edge, "approach", node)
            if r.q_lift is not None:
                self._held_line(cur, node, r.q_lift, "lift", edge, "lift")
        except GroundingFailed as exc:
            return f"{exc.what} failed: {exc.why}"
        return ""

    def ground(self, steps: list[Step], q0: NDArray[np.float64], release_at_goal: bool = True
               ) -> tuple[list[Action], list[tuple[Node | None, Node]], NDArray[np.float64]]:
        """Actions with segments for one goal's node path, starting at ``q0``; also the
        graph edge each action comes from (so a later stage can block it). A path
        that starts ``held`` (the tool still in the hand from the last goal) has no
        pick; ``release_at_goal`` False leaves the tool placed but in the hand."""
        cur = _Cursor(np.array(q0, dtype=float, copy=True))
        home = self.w.home
        actions: list[Action] = []
        edges: list[tuple[Node | None, Node]] = []
        first = steps[0].node
        if steps[0].edge != "held":
            segs = self._others_home(cur, first, (None, first))
            segs += self.pick(cur, first, (None, first))
            actions.append(Pick(first[2], first[1], first[0], segments=tuple(segs)))
            edges.append((None, first))
        last = len(steps) - 1
        for k in range(1, len(steps)):
            prev, node, step = steps[k - 1].node, steps[k].node, steps[k]
            edge = (prev, node)
            pose = self.g.poses[node[0]]
            if step.edge == "transfer":
                r = self.g.reach(node)
                assert r is not None
                segs = []
                if self.g.poses[prev[0]].kind == "table":
                    segs.append(self.lift(cur, prev, edge))
                target = r.q_lift if pose.kind == "table" else r.q_grasp
                segs.append(self._carry(cur, node, target, edge))
                actions.append(Transfer(node[2], node[0], pose.kind == "air",
                                        segments=tuple(segs)))
                edges.append(edge)
                if pose.kind == "table":
                    where = f"place at {node[0]}"
                    actions.append(Place(node[2], node[0], segments=(
                        self.lower(cur, node, edge, where),)))
                    edges.append(edge)
                if k == last and release_at_goal:
                    actions.append(Release(node[2], segments=(
                        self.depart(cur, node, edge, f"release at {node[0]}"),)))
                    edges.append(edge)
            elif step.edge == "regrasp":
                what = f"regrasp at {node[0]}"
                segs = [self.depart(cur, prev, edge, what)]
                if prev[2] != node[2]:
                    segs.append(self._free(cur, prev[2], home, self._resting(node), "free",
                                           frozenset(), edge, f"{what}: {prev[2]} home"))
                segs += self.pick(cur, node, edge)
                actions.append(Regrasp(prev[2], node[2], node[1], node[0], segments=tuple(segs)))
                edges.append(edge)
            else:  # handover
                what = f"handover at {node[0]}"
                r = self.g.reach(node)
                rp = self.g.reach(prev)
                assert r is not None and rp is not None
                giver = prev[2]
                held = self._carried(prev)
                segs = [
                    self._free(cur, node[2], r.q_pre, held, "free", frozenset({giver}), edge,
                               f"{what}: {node[2]} to pre-grasp"),
                    self._line(cur, node[2], r.q_grasp, Scene(
                        tool=held.tool, tool_holders=frozenset({node[2]})), "approach",
                        frozenset({giver}), edge, f"{what}: {node[2]} approach", node),
                ]
                taken = self._carried(node)
                segs.append(self._line(cur, giver, rp.q_pre, Scene(
                    tool=taken.tool, tool_holders=frozenset({giver})), "depart",
                    frozenset({node[2]}), edge, f"{what}: {giver} depart", prev))
                segs.append(self._free(cur, giver, home, taken, "free", frozenset({node[2]}),
                                       edge, f"{what}: {giver} home"))
                actions.append(Handover(giver, node[2], node[1], node[0], segments=tuple(segs)))
                edges.append(edge)
        return actions, edges, cur.q
