"""Clearance certified between the validator's samples (``validate --clearance``).

Between two consecutive re-check times the plan's joints move on a straight line
(the validator reads the trajectories as linear between their points, and every
point is a re-check time). Over such an interval every body's displacement is
bounded through the kinematic chain (:mod:`tamp_tether.world.bounds`): robot links
by their joints, the tool by the hand holding it (nothing while it rests), the
slider by its hand, each cable segment by its two ends (the tool's attach point,
the slider, the gadget's source) and the trimming of its ends. For two links of one
robot only the joints that do not carry both count.

A pair at distances ``d_a`` and ``d_b`` at the ends, whose bodies together move at
most ``m``, keeps at least ``max((d_a + d_b - m) / 2, d_a - m, d_b - m)`` throughout
(:func:`tamp_tether.world.bounds.interval_lower_bound`). Every checked pair of the
scene is bounded: at each end by the gap between its shapes' world boxes, measured
exactly when that gap is under the measuring distance, or when its bound is not good
enough. An interval is split at its middle (measured anew there) while a pair's
bound is below :data:`KEEP` of its distance at the ends (the first
:data:`KEEP_DEPTH` halvings) or not above zero (up to :data:`MAX_DEPTH`
halvings); a bound still not above zero then is *not certified*: a contact between
the samples cannot be ruled out there.

The certified minimum per class is the smallest bound over all intervals: a distance
the plan keeps at every instant, not only at the samples.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from tamp_tether.world.bounds import ChainBounds, interval_lower_bound
from tamp_tether.world.collision import CLEARANCE_CLASSES, Scene

#: Halvings of one re-check interval before a bound not above zero is called not
#: certified.
MAX_DEPTH = 8
#: An interval is split until every pair's bound is at least this share of its
#: distance at the interval's ends (so the certified figure says something of the
#: sampled one), or MAX_DEPTH.
KEEP = 0.5
#: ... for the first this many halvings; beyond them only a bound not above zero is
#: split (bounds the refining work at 2^KEEP_DEPTH probes per interval).
KEEP_DEPTH = 3


@dataclass
class Probe:
    """One instant: the joints, the scene measured there (the context it was built in:
    who holds the tool, with which grasp; the same context gives the same scene
    rules), the scene's checked pairs (pair indices) with a lower bound on each
    pair's distance (exact where ``exact``), and the cable's points (attach, slider
    bottom, slider top, source; or attach, source); ``sampled``: one of the
    validator's own re-check instants (False: the middle of a split interval)."""

    t: float
    q: NDArray[np.float64]
    scene: Scene
    context: tuple
    pairs: NDArray[np.int64]
    dist: NDArray[np.float64]
    exact: NDArray[np.bool_]
    cable: NDArray[np.float64]
    sampled: bool = True


@dataclass(frozen=True)
class Movers:
    """Who moves the movable bodies over an interval: the arms holding the tool (at
    either end) with the radius of a ball about their TCP holding the tool, the
    slider arm, the arm carrying the gadget's source (None: a fixed source)."""

    tool: tuple[tuple[str, float], ...] = ()
    slider_arm: str | None = None
    source_arm: str | None = None


@dataclass
class Certified:
    """Per class the certified smallest distance [m] (None: no pair of the class),
    the pair and interval that gave it; the runs of intervals not certified (t_a, t_b,
    class, bodies; a pair in contact at a sample is the sampled check's collision, not
    listed here); intervals, splits and pairs measured exactly afterwards (counts)."""

    minimum: dict[str, float | None] = field(default_factory=dict)
    where: dict[str, tuple[str, str, float, float]] = field(default_factory=dict)
    uncertified: list[tuple[float, float, str, str, str]] = field(default_factory=list)
    intervals: int = 0
    splits: int = 0
    measured: int = 0


class Certifier:
    """Bounds the clearance of every pair over every interval between two probes.

    Args:
        world: The world (its kinematic model and collision bodies).
        within: Pairs whose boxes come closer than this [m] are measured exactly.
        slider_radius: Radius of a ball about the slider arm's TCP holding the slider.
        trims: How far the cable capsules are cut back from their ends [m] (largest).
        scene_at: ``scene_at(q, context)``: the scene (and the cable's points) at ``q``.
    """

    def __init__(self, world, within: float, slider_radius: float, trims: float,
                 scene_at: Callable[[NDArray[np.float64], tuple],
                                    tuple[Scene, NDArray[np.float64]]]) -> None:
        self.coll = world.collision.exact()  # no planning margins
        self.within = within
        self.scene_at = scene_at
        self.chain = ChainBounds(world.kin.model)
        names = self.coll.body_kinds()
        self._body = {n: i for i, (n, _) in enumerate(names)}
        self.n_bodies = len(names)
        balls = self.coll.body_balls()
        self._ball_body = np.array([self._body[n] for n in balls], dtype=np.int64)
        self._joints = np.array([j for j, _, _ in balls.values()], dtype=np.int64)
        self._centres = np.array([c for _, c, _ in balls.values()])
        self._radii = np.array([r for _, _, r in balls.values()])
        self._tcp = {a: self.coll.tcp_joint(a) for a in world.kin.arms}
        self._pa, self._pb, classes = self.coll.pair_table()
        self._class = np.array([CLEARANCE_CLASSES.index(c) for c in classes], dtype=np.int64)
        self._names = [n for n, _ in names]
        robot_of = [n.split("/", 1)[0] if k == "robot" else "" for n, k in names]
        self._same_robot = np.array([robot_of[a] != "" and robot_of[a] == robot_of[b]
                                     for a, b in zip(self._pa, self._pb, strict=True)])
        self._ball_of = {int(b): i for i, b in enumerate(self._ball_body)}
        self.slider_radius = slider_radius
        self.trims = trims
        self.out = Certified(minimum={c: None for c in CLEARANCE_CLASSES})

    # --- probes --------------------------------------------------------------------
    def probe(self, t: float, q: NDArray[np.float64], context: tuple,
              scene: Scene | None = None, cable: NDArray[np.float64] | None = None) -> Probe:
        """Every checked pair's distance bound at q in ``context`` (``scene`` and
        ``cable``: the scene and cable there, when the caller has them)."""
        if scene is None or cable is None:
            scene, cable = self.scene_at(q, context)
        pairs, gap = self.coll.pair_gaps(q, scene)
        exact = gap < self.within
        dist = gap.copy()
        if exact.any():
            dist[exact] = self.coll.pair_distances(q, scene, pairs[exact])
        return Probe(t, q, scene, context, pairs, dist, exact, cable)

    def _measure(self, p: Probe, which: NDArray[np.bool_]) -> None:
        """Measure the pairs ``which`` (a mask over ``p.pairs``) of a probe exactly."""
        todo = which & ~p.exact
        if todo.any():
            p.dist[todo] = self.coll.pair_distances(p.q, p.scene, p.pairs[todo])
            p.exact |= todo
            self.out.measured += int(todo.sum())

    # --- bounds --------------------------------------------------------------------
    def moved(self, a: Probe, b: Probe, movers: Movers
              ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Per body index, a bound [m] on how far it moves from a to b; with the joint
        step and the joints' placements at a."""
        dq = self.chain.step(a.q, b.q)
        Ts = self.chain.frames(a.q)
        out = np.zeros(self.n_bodies)
        extra: list[tuple[str, int, NDArray[np.float64], float]] = []

        def tcp(arm: str) -> tuple[int, NDArray[np.float64]]:
            j, T = self._tcp[arm]
            return j, Ts[j, :3, :3] @ T[:3, 3] + Ts[j, :3, 3]

        for arm, r in movers.tool:
            j, c = tcp(arm)
            extra += [("tool", j, c, r), ("attach", j, np.asarray(a.cable[0], float), 0.0)]
        if movers.slider_arm is not None:
            j, c = tcp(movers.slider_arm)
            extra += [("slider", j, c, self.slider_radius), ("slider point", j, c, 0.0)]
        if movers.source_arm is not None:
            j = self._tcp[movers.source_arm][0]
            extra.append(("source", j, np.asarray(a.cable[-1], float), 0.0))
        ej = np.array([e[1] for e in extra], dtype=np.int64)
        ec = np.array([e[2] for e in extra]).reshape(-1, 3)
        er = np.array([e[3] for e in extra])
        n = len(self._joints)
        centres = np.einsum("nij,nj->ni", Ts[self._joints, :3, :3], self._centres) \
            + Ts[self._joints, :3, 3]
        both = self.chain.moved(Ts, np.concatenate([self._joints, ej]),
                                np.concatenate([centres, ec]),
                                np.concatenate([self._radii, er]), dq)
        robot, more = both[:n], both[n:]
        out[self._ball_body] = robot
        named: dict[str, float] = {}
        for (name, *_), v in zip(extra, more.tolist(), strict=True):
            named[name] = max(named.get(name, 0.0), v)
        for name in ("tool", "slider"):
            if name in self._body:
                out[self._body[name]] = named.get(name, 0.0)
        tool, tcp_pt, src = (named.get(k, 0.0) for k in ("attach", "slider point", "source"))
        ends = [tool, tcp_pt, tcp_pt, src] if len(a.cable) >= 4 else [tool, src]
        for k in range(len(ends) // 2):
            e0, e1 = ends[2 * k], ends[2 * k + 1]
            i0, i1 = (0, 1) if k == 0 and len(ends) == 4 else (2 * k, -1)
            length = min(float(np.linalg.norm(p.cable[i1] - p.cable[i0])) for p in (a, b))
            turn = 2.0 * (e0 + e1) / max(length - e0 - e1, 1e-3)  # the direction's change
            out[self._body[f"cable/{k}"]] = max(e0, e1) + self.trims * min(turn, 2.0)
        return out, dq, Ts

    def _relative(self, pair: int, dq, Ts) -> float | None:
        """For two links of one robot: a bound on how far they move against each other
        (the joints that carry both do not change their distance)."""
        ia, ib = self._ball_of.get(int(self._pa[pair])), self._ball_of.get(int(self._pb[pair]))
        if ia is None or ib is None:
            return None
        ja, jb = self._joints[ia], self._joints[ib]
        d = np.where(self.chain.common(ja, jb), 0.0, dq)
        idx = np.array([ia, ib])
        centres = np.einsum("nij,nj->ni", Ts[self._joints[idx], :3, :3], self._centres[idx]) \
            + Ts[self._joints[idx], :3, 3]
        return float(self.chain.moved(Ts, self._joints[idx], centres, self._radii[idx],
                                      d).sum())

    def _lower(self, a: Probe, b: Probe, m: NDArray[np.float64], keep: float):
        """Per pair: the lower bound over the interval, and whether it is good enough
        (above zero; at least ``keep`` of the distance at the ends, the within for pairs
        known only by their boxes)."""
        da, db = a.dist, b.dist
        lb = interval_lower_bound(da, db, m)
        lb = np.minimum(lb, np.where(a.exact, da, np.inf))
        lb = np.minimum(lb, np.where(b.exact, db, np.inf))
        ref = np.minimum(np.where(a.exact, da, self.within), np.where(b.exact, db, self.within))
        # a pair in contact at a sampled end is a collision the sampled check reports:
        # nothing to certify there, and splitting does not change that
        touching = self._contact(a) | self._contact(b)
        return lb, touching | ((lb > 0.0) & (lb >= keep * ref))

    @staticmethod
    def _contact(p: Probe) -> NDArray[np.bool_]:
        """The pairs in contact at a probe that is one of the validator's samples."""
        return p.exact & (p.dist <= 0.0) if p.sampled else np.zeros(len(p.pairs), dtype=bool)

    # --- intervals -----------------------------------------------------------------
    def interval(self, a: Probe, b: Probe, movers: Movers) -> None:
        """Certify the move a -> b between two consecutive re-check times (``b.context``
        is the interval's: a is measured in it again when it differs)."""
        self.out.intervals += 1
        if a.context != b.context:
            a = self.probe(a.t, a.q, b.context)  # (still the sample a)
        self._interval(a, b, movers, 0)

    def _interval(self, a: Probe, b: Probe, movers: Movers, depth: int) -> None:
        pairs = b.pairs
        if not np.array_equal(a.pairs, pairs):  # (the same context: never)
            raise ValueError("certify: the two ends check different pairs")
        keep = KEEP if depth < KEEP_DEPTH else 0.0
        body_m, dq, Ts = self.moved(a, b, movers)
        m = body_m[self._pa[pairs]] + body_m[self._pb[pairs]]
        lb, ok = self._lower(a, b, m, keep)
        if not ok.all():  # measure those exactly, and two links of one robot relatively
            bad = ~ok
            self._measure(a, bad)
            self._measure(b, bad)
            for i in np.flatnonzero(bad & self._same_robot[pairs]):
                r = self._relative(int(pairs[i]), dq, Ts)
                if r is not None:
                    m[i] = min(m[i], r)
            lb, ok = self._lower(a, b, m, keep)
        if not ok.all() and depth < MAX_DEPTH:
            self.out.splits += 1
            mid = self.probe((a.t + b.t) / 2.0, (a.q + b.q) / 2.0, b.context)
            mid.sampled = False
            self._interval(a, mid, movers, depth + 1)
            self._interval(mid, b, movers, depth + 1)
            return
        cls = self._class[pairs]
        for c, name in enumerate(CLEARANCE_CLASSES):
            sel = np.flatnonzero(cls == c)
            if len(sel) == 0:
                continue
            i = int(sel[np.argmin(lb[sel])])
            self._note(name, float(lb[i]), int(pairs[i]), a.t, b.t)
        contact = self._contact(a) | self._contact(b)
        for i in np.flatnonzero((lb <= 0.0) & ~contact):
            k = int(pairs[i])
            run = (CLEARANCE_CLASSES[self._class[k]], self._names[self._pa[k]],
                   self._names[self._pb[k]])
            last = self.out.uncertified[-1] if self.out.uncertified else None
            if last is not None and last[2:] == run and abs(last[1] - a.t) < 1e-12:
                self.out.uncertified[-1] = (last[0], b.t, *run)  # one run of intervals
            else:
                self.out.uncertified.append((a.t, b.t, *run))

    def _note(self, cls: str, lb: float, pair: int, t_a: float, t_b: float) -> None:
        best = self.out.minimum.get(cls)
        if best is None or lb < best:
            self.out.minimum[cls] = lb
            self.out.where[cls] = (self._names[self._pa[pair]], self._names[self._pb[pair]],
                                   t_a, t_b)
