"""The regrasp graph of the master robot and its search.

A node is (tool pose, grasp, arm): the arm holds the tool at that pose with that
grasp. Nodes are evaluated lazily (IK for pre-grasp, grasp and, on the table,
lift; each collision-free) and memoised. Edges:

- transfer: same grasp and arm, another pose (the hand carries the tool);
- regrasp: same table pose, another grasp or arm (release and grasp again);
- handover: same pose in the air, the other arm (both hold, then one lets go).

Cost: ``REGRASP_COST`` per regrasp and handover, plus the joint-space length
[rad] of the arm moves, so fewer regrasps and handovers always win and motion
length breaks ties. A later stage (the assistant) adds its trouble to the costs:
``trouble(edge)`` and ``trouble_at(pose)`` count its failures there, and each
costs ``TROUBLE_COST`` (a failed edge) or ``POSE_TROUBLE_COST`` (entering a pose
where it failed) more, so the search tries other ways first but is never left
without one by the assistant alone. The search is A* with lazy node evaluation: a node's
feasibility and its real edge cost are computed when it is popped; the
heuristic (0 when the node's grasp can place the tool at the goal, else one
regrasp; one handover for a tool just carried into the air, which is handed over
next) never overestimates. A search state is a node and whether the tool was just
carried into the air there.
"""

from __future__ import annotations

import hashlib
import heapq
import logging
import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from tamp_tether import deadline
from tamp_tether.errors import PlanningFailed
from tamp_tether.geometry import inv, rotation_angle
from tamp_tether.task.grasps import Grasp, hand_points, hand_solids, hands_collide
from tamp_tether.task.node_cache import NodeCache, entry_key
from tamp_tether.task.placements import ToolPose
from tamp_tether.world.collision import Attached, Scene
from tamp_tether.world.ik import IKOptions, PoseTarget
from tamp_tether.world.world import World

log = logging.getLogger(__name__)

REGRASP_COST = 100.0
#: Extra cost of an edge per failure of a later stage on it: the search takes up to
#: two more regrasps or handovers before it tries that edge again.
TROUBLE_COST = 2.0 * REGRASP_COST
#: Extra cost of entering a pose per failure of a later stage at it (another grasp
#: or arm there is tried after one more regrasp or handover elsewhere).
POSE_TROUBLE_COST = REGRASP_COST
#: A TCP moves at most this far per radian of joint-space motion of a NEXTAGE-
#: class arm (sum of link lengths, rounded up) [m/rad]: distance / this is a
#: lower bound of the joint-space length of a transfer.
TCP_PER_RAD = 0.9
Node = tuple[str, int, str]  # (pose name, grasp index, arm)
State = tuple[Node, str]  # (node, "carried" into the air by a transfer, else "free")


def _node_key(node: Node) -> int:
    """A stable 64-bit key of a node (Python's hash of a str changes per process)."""
    return int.from_bytes(hashlib.blake2b(repr(node).encode(), digest_size=8).digest(), "big")


@dataclass(frozen=True)
class GraphOptions:
    """Attributes:
    pregrasp_distance: Back-off along the approach axis [m].
    lift_height: Vertical lift after a grasp on the table [m].
    ik_restarts: Random IK restarts per table node, after the attempt from home.
    air_ik_restarts: Random IK restarts per node in the air (a handover pose's
        orientations are far from home's, and the other hand must fit beside it).
    ik_stall_iterations: Give up an IK attempt still far off after this many steps.
    max_expansions: Give up a search after this many node expansions.
    max_evaluations: The graph's work budget: give up when this many nodes have been
        evaluated (IK and collision tests) over its whole life, every search and
        every replan of one solve. A deterministic end for a search that would
        otherwise run into the wall-clock cap (the most any shipped task or any
        task of the random suite that planned needed: 29 208, tms alone).
    max_transfer_turn: Largest rotation [rad] of the tool between the two ends of one
        transfer (None: any). With a cable, a large turn twists it and sweeps the
        arm through it; the tool is then turned in steps, by regrasps.
    """

    pregrasp_distance: float = 0.08
    lift_height: float = 0.08
    ik_restarts: int = 1
    air_ik_restarts: int = 5
    ik_stall_iterations: int = 12
    max_expansions: int = 4000
    max_evaluations: int = 100_000
    max_transfer_turn: float | None = None


@dataclass(frozen=True)
class NodeReach:
    """IK solutions of a feasible node (full configurations)."""

    q_grasp: NDArray[np.float64]
    q_pre: NDArray[np.float64]
    q_lift: NDArray[np.float64] | None  # table poses only


@dataclass(frozen=True)
class Step:
    """One edge of a found path: how the node was reached from the previous one."""

    node: Node
    edge: str  # pick | held (already in the hand) | transfer | regrasp | handover


@dataclass
class SearchStats:
    evaluated: int = 0
    feasible: int = 0
    expansions: int = 0
    failures: Counter = field(default_factory=Counter)


class NoPath(PlanningFailed):
    """No sequence reaches the goal; ``why`` summarises what failed."""

    def __init__(self, why: str) -> None:
        super().__init__(why)
        self.why = why


class BudgetSpent(NoPath):
    """The graph's work budget (``GraphOptions.max_evaluations``) is spent."""


class RegraspGraph:
    """Lazy regrasp graph over a fixed set of poses and grasps.

    Args:
        world: The world.
        grasps: Grasps of the tool (same list for every master arm).
        poses: Every pose a node may use (start, goals, placements, handovers).
        arms: Master arms.
        rng: Random generator (IK restarts).
        node_test: A further test ``node_test(q, T_world_tool, arm)`` of a feasible node
            at its grasp and lift configurations: "" when it passes, else why not (the
            carry limits: the cable exit upright, the tool over the table, the CSH
            baseline's straight cable clear).
    """

    def __init__(self, world: World, grasps: list[Grasp], poses: list[ToolPose],
                 arms: list[str], rng: np.random.Generator,
                 options: GraphOptions | None = None, node_test=None,
                 cache_setting: str | None = None) -> None:
        self.world = world
        self.node_test = node_test
        self.grasps = grasps
        self.poses = {p.name: p for p in poses}
        self.arms = arms
        # every node draws its IK restarts from its own generator, seeded from this
        self._seed_base = int(rng.integers(0, 2**63))
        self.opt = options or GraphOptions()
        #: node verdicts on disk (:mod:`tamp_tether.task.node_cache`); ``cache_setting``
        #: names what the node test depends on (None: no disk cache)
        self.nodes = NodeCache(None) if cache_setting is None else NodeCache.open(
            world, f"{self.opt!r}|{cache_setting}|{sorted(arms)}|{self._seed_base}")
        self._reach: dict[Node, NodeReach | str] = {}
        self._pairs: dict[tuple[Node, Node], bool] = {}
        self._hands: dict[tuple[int, str, int, str], bool] = {}
        self.stats = SearchStats()
        self.blocked: set[tuple[Node, Node]] = set()
        self.blocked_nodes: set[Node] = set()
        #: why a node was blocked (for messages only; the search reads blocked_nodes)
        self.block_reasons: dict[Node, str] = {}
        self.trouble: Counter = Counter()  # (prev node or None, node) -> failures there
        self.trouble_at: Counter = Counter()  # pose name -> failures entering it
        # search results, with what each search read of the blocks and troubles above
        self._searches: dict[tuple, tuple[list[Step], dict[tuple, object]]] = {}
        self._reads: dict[tuple, object] | None = None  # the running search's reads
        #: grounded motions of node paths (``tms.plan_task``'s memo across replans)
        self.grounded: dict = {}
        #: carries grounded in this solve by (arm, grasp): (start, end, path) each; a carry
        #: that fails the other way round is such a path backwards
        self.carries: dict = {}
        self._estimates: dict[tuple[str, str], float] = {}
        self._reach_radius = {arm: world.cell_value(("wrist_reach", arm),
                                                    lambda arm=arm: self._wrist_reach(arm))
                              for arm in arms}
        self._hand_points = {arm: hand_points(world, arm) for arm in arms}
        self._hand_solids = {arm: hand_solids(world, arm) for arm in arms}
        self._tcp_offsets = {arm: self._tcp_offset(arm) for arm in arms}

    def _wrist_reach(self, arm: str) -> tuple[NDArray[np.float64], float]:
        """Shoulder position and the largest shoulder -> wrist (hand link) distance [m]
        over a joint-space sample: a TCP whose wrist lies farther is unreachable."""
        kin = self.world.kin
        a = kin.arms[arm]
        q = self.world.home
        rng = np.random.default_rng(0)
        # the first joint turns about its own origin: the shoulder does not move
        shoulder = kin.frame_pose(q, a.joints[0])[:3, 3]
        far = 0.0
        for _ in range(400):
            q[a.q_index] = rng.uniform(a.lower, a.upper)
            wrist = kin.frame_pose(q, a.hand_link)[:3, 3]
            far = max(far, float(np.linalg.norm(wrist - shoulder)))
        return shoulder, far * 1.02
    # --- node evaluation ------------------------------------------------------
    def reach(self, node: Node) -> NodeReach | None:
        """IK + collision for a node (memoised); None when infeasible."""
        r = self._reach.get(node)
        if r is None:
            if self.stats.evaluated >= self.opt.max_evaluations:
                raise BudgetSpent(f"the regrasp graph's work budget is spent "
                                  f"({self.opt.max_evaluations} nodes evaluated)")
            r = self._cached(node)
            self._reach[node] = r
            self.stats.evaluated += 1
            if isinstance(r, str):
                self.stats.failures[r] += 1
            else:
                self.stats.feasible += 1
        return None if isinstance(r, str) else r

    def _cached(self, node: Node) -> NodeReach | str:
        """The node's verdict from the disk cache, else evaluated (and kept there when
        the arm's joints alone tell it: the other joints at home, bit for bit)."""
        tp, g = self.poses[node[0]], self.grasps[node[1]]
        key = entry_key(repr(node), tp.T_world_tool, tp.kind, g.T_tool_tcp)
        idx = self.world.kin.arms[node[2]].q_index
        home = self.world.home
        hit = self.nodes.get(key)
        if isinstance(hit, str):
            return hit
        if isinstance(hit, list) and len(hit) == 3:
            def full(v):
                q = home.copy()
                q[idx] = v
                return q
            return NodeReach(full(hit[0]), full(hit[1]), None if hit[2] is None else full(hit[2]))
        r = self._evaluate(node)
        if isinstance(r, str):
            self.nodes.put(key, r)
            return r
        qs = [r.q_grasp, r.q_pre, r.q_lift]
        rest = np.ones(len(home), dtype=bool)
        rest[idx] = False
        if all(q is None or np.array_equal(q[rest], home[rest]) for q in qs):
            self.nodes.put(key, [None if q is None else q[idx].tolist() for q in qs])
        return r

    def failure(self, node: Node) -> str:
        r = self._reach.get(node)
        return r if isinstance(r, str) else ""

    def _evaluate(self, node: Node) -> NodeReach | str:
        """IK attempts from home, then from random configurations drawn from the node's
        own generator (so a node's verdict does not depend on what was evaluated
        before it); an attempt whose solution collides or has no pre-grasp or lift goes
        on to the next start. Returns the solution, or the failure of the attempt that
        got furthest."""
        pose_name, gi, arm = node
        w, opt = self.world, self.opt
        tp = self.poses[pose_name]
        g = self.grasps[gi]
        T_tcp = tp.T_world_tool @ g.T_tool_tcp
        table = tp.kind == "table"
        if table:
            low = float(np.min(T_tcp[:3, :3] @ self._hand_points[arm].T, axis=1)[2] + T_tcp[2, 3])
            if low < w.table.top - 1e-3:
                return "hand below the table top"
        shoulder, radius = self._reach_radius[arm]
        wrist = T_tcp[:3, 3] - self._tcp_offsets[arm] * T_tcp[:3, 2]
        if np.linalg.norm(wrist - shoulder) > radius:
            return "no IK at grasp"
        a = w.kin.arms[arm]
        rng = np.random.default_rng([self._seed_base, _node_key(node)])
        restarts = opt.ik_restarts if table else opt.air_ik_restarts
        best = (-1, "no IK at grasp")
        for attempt in range(1 + restarts):
            q0 = w.home.copy()
            if attempt > 0:
                q0[a.q_index] = rng.uniform(a.lower, a.upper)
            r = self._attempt(tp, g, arm, T_tcp, q0)
            if isinstance(r, NodeReach):
                return r
            if r[0] > best[0]:
                best = r
        return best[1]

    def _attempt(self, tp: ToolPose, g: Grasp, arm: str, T_tcp, q0
                 ) -> NodeReach | tuple[int, str]:
        """One IK attempt at a node from ``q0``: the solution, or (how far it got,
        why it failed)."""
        w, opt = self.world, self.opt
        table = tp.kind == "table"
        frame = w.kin.arms[arm].tcp_frame
        res = w.ik.solve(q0, [PoseTarget(frame, T_tcp)], [arm],
                         IKOptions(stall_iterations=opt.ik_stall_iterations))
        if not res.converged:
            return 0, "no IK at grasp"
        held = Scene(tool=tp.T_world_tool, tool_holders=frozenset({arm}), tool_resting=table)
        if w.collision.in_collision(res.q, held):
            return 1, "collision at grasp"
        T_pre = T_tcp.copy()
        T_pre[:3, 3] -= opt.pregrasp_distance * T_tcp[:3, 2]
        pre = w.ik.solve(res.q, [PoseTarget(frame, T_pre)], [arm], IKOptions())
        if not pre.converged:
            return 2, "no IK at pre-grasp"
        if w.collision.in_collision(pre.q, Scene(tool=tp.T_world_tool, tool_resting=table)):
            return 3, "collision at pre-grasp"
        q_lift = None
        if table:
            T_lift = T_tcp.copy()
            T_lift[2, 3] += opt.lift_height
            lift = w.ik.solve(res.q, [PoseTarget(frame, T_lift)], [arm], IKOptions())
            if not lift.converged:
                return 4, "no IK at lift"
            carried = Scene(tool=Attached(arm, inv(g.T_tool_tcp)))
            if w.collision.in_collision(lift.q, carried):
                return 5, "collision at lift"
            q_lift = lift.q
        if self.node_test is not None:
            why = self.node_test(res.q, tp.T_world_tool, arm)
            if why:
                return 6, f"{why} at grasp"
            T_lifted = w.kin.tcp_pose(q_lift, arm) @ inv(g.T_tool_tcp) \
                if q_lift is not None else None
            why = self.node_test(q_lift, T_lifted, arm) if T_lifted is not None else ""
            if why:
                return 7, f"{why} at lift"
        return NodeReach(res.q, pre.q, q_lift)

    def _tcp_offset(self, arm: str) -> float:
        kin = self.world.kin
        a = kin.arms[arm]
        T = kin.frame_poses(self.world.home, [a.hand_link, a.tcp_frame])
        return float(np.linalg.norm(T[1][:3, 3] - T[0][:3, 3]))

    def handover_ok(self, giver: Node, taker: Node) -> bool:
        """Both arms hold the tool at the handover pose without collision."""
        key = (giver, taker)
        ok = self._pairs.get(key)
        if ok is None:
            a, b = self.reach(giver), self.reach(taker)
            ok = False
            if a is not None and b is not None:
                q = a.q_grasp.copy()
                idx = self.world.kin.arms[taker[2]].q_index
                q[idx] = b.q_grasp[idx]
                T = self.poses[giver[0]].T_world_tool
                both = Scene(tool=T, tool_holders=frozenset({giver[2], taker[2]}))
                ok = not self.world.collision.in_collision(q, both)
                # the taker's pre-grasp must also clear the giver's hand
                q_pre = a.q_grasp.copy()
                q_pre[idx] = b.q_pre[idx]
                ok = ok and not self.world.collision.in_collision(
                    q_pre, Scene(tool=T, tool_holders=frozenset({giver[2]})))
            self._pairs[key] = ok
        return ok

    def hands_clear(self, gi: int, giver: str, gj: int, taker: str) -> bool:
        """The taker's hand, at its grasp and at its pre-grasp, clears the giver's hand
        (both fixed to the tool, so this holds at every handover pose or at none)."""
        key = (gi, giver, gj, taker)
        ok = self._hands.get(key)
        if ok is None:
            T_gi = self.grasps[gi].T_tool_tcp
            T_gj = self.grasps[gj].T_tool_tcp
            back = np.eye(4)
            back[2, 3] = -self.opt.pregrasp_distance
            ha, hb = self._hand_solids[giver], self._hand_solids[taker]
            ok = not (hands_collide(ha, T_gi, hb, T_gj) or hands_collide(ha, T_gi, hb, T_gj @ back))
            self._hands[key] = ok
        return ok

    # --- costs ------------------------------------------------------------------
    def _arm_distance(self, arm: str, qa: NDArray[np.float64], qb: NDArray[np.float64]) -> float:
        idx = self.world.kin.arms[arm].q_index
        return float(np.linalg.norm(qa[idx] - qb[idx]))

    def _carry_config(self, node: Node, r: NodeReach) -> NDArray[np.float64]:
        return r.q_lift if r.q_lift is not None else r.q_grasp

    def edge_cost(self, prev: Node | None, node: Node, edge: str) -> float:
        """Real cost of reaching ``node`` (evaluated) from ``prev`` (evaluated), with
        the later stages' trouble there."""
        return self._motion_cost(prev, node, edge) + self._trouble_cost(prev, node)

    def _motion_cost(self, prev: Node | None, node: Node, edge: str) -> float:
        r = self._reach[node]
        assert isinstance(r, NodeReach)
        arm = node[2]
        if prev is None:
            return self._arm_distance(arm, self.world.home, r.q_pre)
        p = self._reach[prev]
        assert isinstance(p, NodeReach)
        if edge == "transfer":
            return self._arm_distance(arm, self._carry_config(prev, p), self._carry_config(node, r))
        return REGRASP_COST + self._arm_distance(arm, self.world.home, r.q_pre)

    def _trouble_cost(self, prev: Node | None, node: Node) -> float:
        cost = TROUBLE_COST * self._read("trouble", (prev, node))
        if prev is None or prev[0] != node[0]:  # entering the pose
            cost += POSE_TROUBLE_COST * self._read("trouble_at", node[0])
        return cost

    def _start_failure(self, node: Node) -> str:
        """Why the search cannot start at ``node``: the node test's reason, or why a
        later stage blocked it."""
        if self.reach(node) is None:
            return self.failure(node)
        return f"blocked ({self.block_reasons.get(node, 'by a later stage')})"

    # --- what a search reads of the later stages' blocks and troubles --------------
    def _read(self, what: str, key) -> object:
        """``what`` (blocked, blocked_nodes: membership; trouble, trouble_at: count) at
        ``key``, recorded for the running search."""
        table = getattr(self, what)
        value = table[key] if isinstance(table, Counter) else key in table
        if self._reads is not None:
            self._reads[(what, key)] = value
        return value

    def _still(self, reads: dict[tuple, object]) -> bool:
        """Every block and trouble a finished search read is as it was then."""
        for (what, key), value in reads.items():
            table = getattr(self, what)
            if (table[key] if isinstance(table, Counter) else key in table) != value:
                return False
        return True

    # --- search --------------------------------------------------------------------
    def search(self, start: str, goal: str, via: list[str], held: Node | None = None
               ) -> list[Step]:
        """Cheapest node path from the tool resting at ``start`` to resting at ``goal``
        (see :meth:`_search`). Memoised: a search whose every read of the blocks and
        troubles is unchanged would pop the same states in the same order (nodes and
        their costs are memoised too), so its path is returned again."""
        key = (start, goal, tuple(via), held)
        hit = self._searches.get(key)
        if hit is not None and self._still(hit[1]):
            return list(hit[0])
        self._reads = {}
        try:
            steps = self._search(start, goal, via, held)
            self._searches[key] = (list(steps), self._reads)
        except BudgetSpent as exc:
            raise BudgetSpent(f"{exc.why}, in the search from {start} to {goal}") from None
        finally:
            self._reads = None
        return steps

    def _search(self, start: str, goal: str, via: list[str], held: Node | None = None
                ) -> list[Step]:
        """Cheapest node path from the tool resting at ``start`` to resting at ``goal``.

        Args:
            start, goal: Table pose names.
            via: Intermediate pose names (placements and handover poses).
            held: The tool is still in a hand at ``start`` (this node): the path
                starts there (edge ``held``) instead of with a pick.

        Raises:
            NoPath: no feasible sequence (with the reasons nodes failed).
        """
        goal_ok = {(gi, arm) for gi in range(len(self.grasps)) for arm in self.arms
                   if self.reach((goal, gi, arm)) is not None}
        if not goal_ok:
            why = Counter(self.failure((goal, gi, arm)) for gi in range(len(self.grasps))
                          for arm in self.arms)
            raise NoPath(f"no master hand can grasp the tool at {goal}: "
                         + ", ".join(f"{k}: {v}" for k, v in why.most_common()))
        start_ok = [(gi, arm) for gi in range(len(self.grasps)) for arm in self.arms
                    if self.reach((start, gi, arm)) is not None
                    and not self._read("blocked_nodes", (start, gi, arm))]
        if held is not None:
            start_ok = [(held[1], held[2])]
        if not start_ok:
            why = Counter(self._start_failure((start, gi, arm)) for gi in range(len(self.grasps))
                          for arm in self.arms)
            raise NoPath(f"no master hand can grasp the tool at {start} and pick it up: "
                         + ", ".join(f"{k}: {v}" for k, v in why.most_common()))

        to_goal = {name: self._transfer_estimate(name, goal) for name in self.poses}
        kinds = {name: p.kind for name, p in self.poses.items()}

        def h(node: Node, mode: str = "free") -> float:
            # a tool carried into the air is handed over next: one more handover
            if mode == "carried":
                return REGRASP_COST + to_goal[node[0]]
            return to_goal[node[0]] + (0.0 if (node[1], node[2]) in goal_ok else REGRASP_COST)

        # A search state is a node and how the tool got there: carried into a pose in
        # the air ("carried"), the hand is there to hand over, and that is its only
        # move (carrying it on to another pose is one transfer, not two).
        counter = 0
        heap: list = []
        for gi, arm in start_ok:
            n = (start, gi, arm)
            first = "pick" if held is None else "held"
            c = self.edge_cost(None, n, "pick") if held is None else 0.0
            heapq.heappush(heap, (c + h(n), counter, c, (n, "free"), None, first, True))
            counter += 1
        parents: dict[State, tuple[State | None, str]] = {}
        closed: set[State] = set()
        targets = [goal, *via]
        expansions = 0
        # The loop below is the search's hot path (hundreds of thousands of pops in a
        # four-arm solve's replans): it reads the blocks through local sets and records
        # what it read in one go at the end, as _read would have, read for read. A
        # node already known to be infeasible is not pushed: popped, it would be
        # dropped unread (the other entries keep their order: the counter only grows).
        where = f"the regrasp graph's search from {start} to {goal}"
        blocked, blocked_nodes = self.blocked, self.blocked_nodes
        read_blocked: set = set()
        read_nodes: set = set()
        memo, hands, estimates = self._reach, self._hands, self._estimates
        grasp_ids = range(len(self.grasps))
        arms = self.arms
        pop, push, check = heapq.heappop, heapq.heappush, deadline.check
        try:
            while heap:
                check(where)
                _f, _, c, state, prev, edge, exact = pop(heap)
                node = state[0]
                if state in closed:
                    continue
                read_nodes.add(node)
                if node in blocked_nodes:
                    continue
                r = memo.get(node)
                if r is None:
                    if self.reach(node) is None:
                        continue
                elif isinstance(r, str):
                    continue
                if edge == "handover" and not self.handover_ok(prev[0], node):
                    continue
                if not exact:  # replace the optimistic estimate by the real cost
                    prev_c = c - self._estimate(prev[0], node, edge)
                    real = prev_c + self.edge_cost(prev[0], node, edge)
                    push(heap, (real + h(*state), counter, real, state, prev, edge, True))
                    counter += 1
                    continue
                closed.add(state)
                parents[state] = (prev, edge)
                if node[0] == goal:
                    self.stats.expansions += expansions
                    return self._unwind(state, parents)
                expansions += 1
                if expansions > self.opt.max_expansions:
                    break
                pose_name, gi, arm = node
                kind = kinds[pose_name]
                if state[1] != "carried":
                    for other in targets:
                        if other in (pose_name, start) or not self._turn_ok(pose_name, other):
                            continue
                        n2 = (other, gi, arm)
                        s2 = (n2, "carried" if kinds[other] == "air" else "free")
                        if s2 in closed or isinstance(memo.get(n2), str):
                            continue
                        read_blocked.add((node, n2))
                        if (node, n2) in blocked:
                            continue
                        est = estimates.get((pose_name, other))
                        if est is None:
                            est = self._transfer_estimate(pose_name, other)
                        push(heap, (c + est + h(*s2), counter, c + est, s2, state,
                                    "transfer", False))
                        counter += 1
                if pose_name in (start, goal):
                    continue
                handover = kind != "table"
                edge2 = "handover" if handover else "regrasp"
                for gj in grasp_ids:
                    for arm2 in arms:
                        if handover:
                            if arm2 == arm:
                                continue
                            ok = hands.get((gi, arm, gj, arm2))
                            if ok is None:
                                ok = self.hands_clear(gi, arm, gj, arm2)
                            if not ok:
                                continue
                        elif gj == gi and arm2 == arm:
                            continue
                        n2 = (pose_name, gj, arm2)
                        s2 = (n2, "free")  # a regrasp or handover leaves the tool free
                        if s2 in closed or isinstance(memo.get(n2), str):
                            continue
                        read_blocked.add((node, n2))
                        if (node, n2) in blocked:
                            continue
                        push(heap, (c + REGRASP_COST + h(*s2), counter, c + REGRASP_COST,
                                    s2, state, edge2, False))
                        counter += 1
        finally:
            if self._reads is not None:
                self._reads.update((("blocked_nodes", k), k in blocked_nodes)
                                   for k in read_nodes)
                self._reads.update((("blocked", k), k in blocked) for k in read_blocked)
        self.stats.expansions += expansions
        raise NoPath(f"no sequence of transfers, regrasps and handovers from {start} to {goal} "
                     f"({expansions} expansions, {self.stats.evaluated} nodes evaluated)")

    def _turn_ok(self, a: str, b: str) -> bool:
        limit = self.opt.max_transfer_turn
        if limit is None:
            return True
        Ra, Rb = self.poses[a].T_world_tool[:3, :3], self.poses[b].T_world_tool[:3, :3]
        return rotation_angle(Ra.T @ Rb) <= limit + 1e-9

    def _estimate(self, prev: Node, node: Node, edge: str) -> float:
        """Optimistic cost before the node is evaluated (never above the real one)."""
        if edge != "transfer":
            return REGRASP_COST
        return self._transfer_estimate(prev[0], node[0])

    def _transfer_estimate(self, a: str, b: str) -> float:
        """Joint-space length a transfer between two tool poses typically takes [rad]:
        translation / TCP_PER_RAD plus the tool rotation angle. Not a strict lower
        bound (a wrist turn can rotate the tool with little joint motion), so the
        search is a weighted A*: regrasp counts stay minimal, motion length is a
        close, not exact, tie-break. Memoised per pose pair."""
        key = (a, b)
        est = self._estimates.get(key)
        if est is None:
            T_a, T_b = self.poses[a].T_world_tool, self.poses[b].T_world_tool
            d = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
            R = T_a[:3, :3].T @ T_b[:3, :3]
            c = max(-1.0, min(1.0, (float(R[0, 0] + R[1, 1] + R[2, 2]) - 1.0) / 2.0))
            est = self._estimates[key] = d / TCP_PER_RAD + math.acos(c)
        return est

    @staticmethod
    def _unwind(state: State, parents: dict[State, tuple[State | None, str]]) -> list[Step]:
        steps = []
        cur: State | None = state
        while cur is not None:
            prev, edge = parents[cur]
            steps.append(Step(cur[0], edge))
            cur = prev
        return steps[::-1]
