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
bound is below :data:`KEEP` of its distance at the ends and below the smallest
figure certified so far in the pair's class (a bound above that cannot set the
class's figure) (the first :data:`KEEP_DEPTH` halvings), or not above zero (up to
:data:`MAX_DEPTH` halvings); a bound still not above zero then is *not certified*:
a contact between the samples cannot be ruled out there.

The validator's samples are certified in runs (:meth:`Certifier.run`): moves in one
context, at most :data:`RUN` of them. A pair is first bounded over a whole run from
its two ends, with the joints' path lengths summed over the run's moves (the chain
bounds hold for any joint path of those lengths, and the distance still shrinks at
most as they add up from either end); a range is enough for a pair it keeps
``within`` apart, or farther than the smallest bound certified so far in the pair's
class (which it then cannot change). The other pairs are bounded over the two halves
from the sample in the middle, and so on (all ranges of one size at once); parts of
at most :data:`LEAVES` moves are bounded move by move (the parts of one pair set all
at once), and the moves still not good enough as above. Far pairs are so bounded
once per run or half-run, not at every sample. The joints' placements and every
shape's world box are computed for all samples of a run at once (numpy); the pairs'
exact distances only where asked for.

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
#: Samples are certified in runs of at most this many moves (see Certifier.run) ...
RUN = 256
#: ... whose parts of at most this many moves are bounded move by move, all at once.
LEAVES = 16


@dataclass
class Probe:
    """One instant: the joints, the scene measured there (the context it was built in:
    who holds the tool, with which grasp; the same context gives the same scene
    rules), the scene's checked pairs (pair indices), per pair index of the whole
    pair table a lower bound on the pair's distance (NaN: not measured at this probe;
    exact where ``exact``; both None until something is measured), and the cable's
    points (attach, slider bottom, slider top,
    source; or attach, source); ``sampled``: one of the validator's own re-check
    instants (False: the middle of a split interval); ``frames``, ``boxes``: the
    joints' placements at q and every shape's world box, when measured with a run
    (:meth:`Certifier.run`)."""

    t: float
    q: NDArray[np.float64]
    scene: Scene
    context: tuple
    pairs: NDArray[np.int64]
    dist: NDArray[np.float64] | None
    exact: NDArray[np.bool_] | None
    cable: NDArray[np.float64]
    sampled: bool = True
    frames: NDArray[np.float64] | None = None
    boxes: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None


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
        self.n_pairs = len(self._pa)
        self._class = np.array([CLEARANCE_CLASSES.index(c) for c in classes], dtype=np.int64)
        self._names = [n for n, _ in names]
        robot_of = [n.split("/", 1)[0] if k == "robot" else "" for n, k in names]
        self._same_robot = np.array([robot_of[a] != "" and robot_of[a] == robot_of[b]
                                     for a, b in zip(self._pa, self._pb, strict=True)])
        self._ball_of = {int(b): i for i, b in enumerate(self._ball_body)}
        # per pair: the balls of its two bodies (-1: a body without one) and how many
        # joints carry both
        self._pair_balls = np.array([[self._ball_of.get(int(a), -1), self._ball_of.get(int(b), -1)]
                                     for a, b in zip(self._pa, self._pb, strict=True)],
                                    dtype=np.int64).reshape(-1, 2)
        self._pair_balls[(self._pair_balls < 0).any(axis=1)] = -1
        self._pair_shared = np.array(
            [self.chain.shared(self._joints[x], self._joints[y]) if x >= 0 else 0
             for x, y in self._pair_balls], dtype=np.int64)
        self.slider_radius = slider_radius
        self.trims = trims
        self.out = Certified(minimum={c: None for c in CLEARANCE_CLASSES})

    # --- probes --------------------------------------------------------------------
    def probe(self, t: float, q: NDArray[np.float64], context: tuple,
              scene: Scene | None = None, cable: NDArray[np.float64] | None = None,
              pairs: NDArray[np.int64] | None = None, lazy: bool = False) -> Probe:
        """Every checked pair's distance bound at q in ``context`` (``scene`` and
        ``cable``: the scene and cable there, when the caller has them; ``pairs``: only
        those pairs, of the scene's checked ones; ``lazy``: none yet, for :meth:`run`)."""
        if scene is None or cable is None:
            scene, cable = self.scene_at(q, context)
        p = Probe(t, q, scene, context, self.coll.checked_pairs(scene), None, None, cable)
        if not lazy:
            self._gaps(p, p.pairs if pairs is None else pairs)
        return p

    def _arrays(self, p: Probe) -> None:
        if p.dist is None:
            p.dist = np.full(self.n_pairs, np.nan)
            p.exact = np.zeros(self.n_pairs, dtype=bool)

    def _gaps(self, p: Probe, pairs: NDArray[np.int64], exact: bool = True) -> None:
        """Bound the pairs ``pairs`` at a probe: by their boxes' gap where not yet known,
        measured exactly where that is under ``within`` (and not measured yet; not with
        ``exact`` False)."""
        self._arrays(p)
        todo = pairs[np.isnan(p.dist[pairs])]
        placed = False
        if len(todo) and p.boxes is not None:
            p.dist[todo] = self.coll.box_gaps(*p.boxes, todo)
        elif len(todo):
            _, p.dist[todo] = self.coll.pair_gaps(p.q, p.scene, todo)
            placed = True
        if not exact:
            return
        close = pairs[~p.exact[pairs] & (p.dist[pairs] < self.within)]
        if len(close):
            p.dist[close] = self.coll.pair_distances(p.q, p.scene, close, placed=placed)
            p.exact[close] = True

    def _boxes(self, seq: list[Probe]) -> None:
        """The joints' placements and every shape's world box at the probes of ``seq``
        not yet measured, all at once (:meth:`_gaps` takes the pairs' gaps from them)."""
        todo = [p for p in seq if p.dist is None and p.boxes is None]
        if not todo:
            return
        frames = self.chain.frames(np.array([p.q for p in todo]))
        lo, hi = self.coll.world_boxes_many(frames, [p.scene for p in todo])
        for k, p in enumerate(todo):
            p.frames, p.boxes = frames[k], (lo[k], hi[k])

    def _measure(self, p: Probe, pairs: NDArray[np.int64]) -> None:
        """Measure the pairs ``pairs`` of a probe exactly."""
        self._arrays(p)
        todo = pairs[~p.exact[pairs]]
        if len(todo):
            p.dist[todo] = self.coll.pair_distances(p.q, p.scene, todo)
            p.exact[todo] = True
            self.out.measured += len(todo)

    # --- bounds --------------------------------------------------------------------
    def _moved(self, q: NDArray[np.float64], cables: NDArray[np.float64],
               dq: NDArray[np.float64], movers: Movers, lengths: NDArray[np.float64],
               pairs: NDArray[np.int64] | None, Ts: NDArray[np.float64] | None = None,
               relative: NDArray[np.int64] | None = None
               ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """Per move and body index, a bound [m] on how far the body moves, for K moves at
        once: from ``q`` (K, nq) with the cable's points ``cables`` (K, points, 3) along
        joint paths whose length per joint is ``dq`` (K, nv) (a straight move's |dq|, or
        the sum over a run of straight moves: the bounds hold for any path of those
        lengths), the cable's segments never shorter than ``lengths`` (K, segments);
        only the bodies of ``pairs`` (None: all; the others 0); ``Ts``: the joints'
        placements (K, joints, 4, 4), when known. Returns the (K, bodies) bounds and, in
        the same pass, for the pairs ``relative``
        (links of one robot) (K, pairs) bounds on how far their two links move against
        each other (the joints that carry both do not change their distance; inf for a
        pair without balls; None without ``relative``)."""
        if Ts is None:
            Ts = self.chain.frames(q)
        K = len(q)
        out = np.zeros((K, self.n_bodies))
        extra: list[tuple[str, int, NDArray[np.float64], float]] = []

        def tcp(arm: str) -> tuple[int, NDArray[np.float64]]:
            j, T = self._tcp[arm]
            return j, Ts[:, j, :3, :3] @ T[:3, 3] + Ts[:, j, :3, 3]

        for arm, r in movers.tool:
            j, c = tcp(arm)
            extra += [("tool", j, c, r), ("attach", j, cables[:, 0], 0.0)]
        if movers.slider_arm is not None:
            j, c = tcp(movers.slider_arm)
            extra += [("slider", j, c, self.slider_radius), ("slider point", j, c, 0.0)]
        if movers.source_arm is not None:
            j = self._tcp[movers.source_arm][0]
            extra.append(("source", j, cables[:, -1], 0.0))
        balls = np.arange(len(self._joints))
        if pairs is not None:
            wanted = np.zeros(self.n_bodies, dtype=bool)
            wanted[self._pa[pairs]] = wanted[self._pb[pairs]] = True
            balls = np.flatnonzero(wanted[self._ball_body])
        n, ne = len(balls), len(extra)
        xs = np.zeros(0, dtype=np.int64)
        still = inverse = None
        if relative is not None:
            # the two balls of each pair, the joints carrying both still (each ball with
            # a number of those joints bounded once)
            xs = np.flatnonzero(self._pair_balls[relative, 0] >= 0)
            span = self.chain.nv + 1
            key = (self._pair_balls[relative[xs]] * span
                   + self._pair_shared[relative[xs]][:, None]).ravel()
            key, inverse = np.unique(key, return_inverse=True)
            still = np.concatenate([np.zeros(n + ne, dtype=np.int64), key % span])
            balls = np.concatenate([balls, key // span])
        joints = self._joints[balls]
        ej = np.array([e[1] for e in extra], dtype=np.int64)
        ec = np.stack([e[2] for e in extra], axis=1) if extra else np.zeros((K, 0, 3))
        er = np.array([e[3] for e in extra])
        Tb = Ts[:, joints]
        centres = np.einsum("knij,nj->kni", Tb[:, :, :3, :3], self._centres[balls]) \
            + Tb[:, :, :3, 3]
        cat = np.concatenate
        both = self.chain.moved(Ts, cat([joints[:n], ej, joints[n:]]),
                                cat([centres[:, :n], ec, centres[:, n:]], axis=1),
                                cat([self._radii[balls[:n]], er, self._radii[balls[n:]]]), dq,
                                still)
        rel = None
        if relative is not None:
            rel = np.full((K, len(relative)), np.inf)
            v = both[:, n + ne:][:, inverse]
            rel[:, xs] = v[:, 0::2] + v[:, 1::2]
        out[:, self._ball_body[balls[:n]]] = both[:, :n]
        named: dict[str, NDArray[np.float64]] = {}
        for k, (name, *_) in enumerate(extra):
            v = both[:, n + k]
            named[name] = np.maximum(named[name], v) if name in named else v
        zero = np.zeros(K)
        for name in ("tool", "slider"):
            if name in self._body:
                out[:, self._body[name]] = named.get(name, zero)
        tool, tcp_pt, src = (named.get(k, zero) for k in ("attach", "slider point", "source"))
        ends = [tool, tcp_pt, tcp_pt, src] if cables.shape[1] >= 4 else [tool, src]
        for k in range(lengths.shape[1]):
            e0, e1 = ends[2 * k], ends[2 * k + 1]
            # the direction's change
            turn = 2.0 * (e0 + e1) / np.maximum(lengths[:, k] - e0 - e1, 1e-3)
            out[:, self._body[f"cable/{k}"]] = (np.maximum(e0, e1)
                                                + self.trims * np.minimum(turn, 2.0))
        return out, rel

    def _pair_moves(self, starts: list[Probe], dq: NDArray[np.float64],
                    lengths: NDArray[np.float64], movers: Movers,
                    pairs: NDArray[np.int64]) -> NDArray[np.float64]:
        """For K moves from the probes ``starts`` (the joints' path lengths ``dq`` (K, nv),
        the cable's segments never shorter than ``lengths`` (K, segments)): per move and
        pair of ``pairs`` (K, pairs), a bound on how far its two bodies move together (two
        links of one robot: no farther than against each other)."""
        own = self._same_robot[pairs]
        known = all(p.frames is not None for p in starts)
        body_m, rel = self._moved(np.array([p.q for p in starts]),
                                  np.array([p.cable for p in starts], float), dq, movers,
                                  np.asarray(lengths, float), pairs,
                                  np.array([p.frames for p in starts]) if known else None,
                                  pairs[own])
        m = body_m[:, self._pa[pairs]] + body_m[:, self._pb[pairs]]
        m[:, own] = np.minimum(m[:, own], rel)
        return m

    @staticmethod
    def lengths(cable: NDArray[np.float64]) -> tuple[float, ...]:
        """The cable's straight segments' lengths (tool -> slider bottom, slider top ->
        source; or tool -> source)."""
        c = np.asarray(cable, float)
        if len(c) >= 4:
            return (float(np.linalg.norm(c[1] - c[0])), float(np.linalg.norm(c[-1] - c[2])))
        return (float(np.linalg.norm(c[-1] - c[0])),)

    def _lengths_of(self, cables: list) -> NDArray[np.float64]:
        """:meth:`lengths` of many cables, (cables, segments)."""
        try:
            c = np.array(cables, dtype=float)
        except ValueError:  # (cables of different point counts)
            return np.array([self.lengths(x) for x in cables])
        if c.ndim != 3:
            return np.array([self.lengths(x) for x in cables])
        if c.shape[1] >= 4:
            return np.stack([np.linalg.norm(c[:, 1] - c[:, 0], axis=1),
                             np.linalg.norm(c[:, -1] - c[:, 2], axis=1)], axis=1)
        return np.linalg.norm(c[:, -1] - c[:, 0], axis=1)[:, None]

    def _lower(self, a: Probe, b: Probe, pairs: NDArray[np.int64], m: NDArray[np.float64],
               keep: float):
        """For the pairs ``pairs``: the lower bound over the move, and whether it is good
        enough (see :meth:`_lower_of`)."""
        return self._lower_of(a.dist[pairs], b.dist[pairs], a.exact[pairs], b.exact[pairs],
                              self._contact(a, pairs) | self._contact(b, pairs), m, keep,
                              self._least(pairs))

    def _lower_of(self, da, db, ea, eb, touching, m, keep: float, least):
        """Element-wise: the lower bound over a move of pairs at ``da``, ``db`` at its
        ends (exact where ``ea``, ``eb``) that together move at most ``m``, and whether
        it is good enough: above zero and at least ``keep`` of the distance at the ends
        (of the within for pairs known only by their boxes) or at least ``least`` (the
        smallest figure so far in the pair's class: a bound above it cannot set the
        class's figure, so splitting the move for it would change nothing reported), or
        ``touching`` (a pair in contact at a sampled end is a collision the sampled
        check reports: nothing to certify there, and splitting does not change that)."""
        lb = interval_lower_bound(da, db, m)
        lb = np.minimum(lb, np.where(ea, da, np.inf))
        lb = np.minimum(lb, np.where(eb, db, np.inf))
        ref = np.minimum(np.where(ea, da, self.within), np.where(eb, db, self.within))
        return lb, touching | ((lb > 0.0) & ((lb >= keep * ref) | (lb >= least)))

    def _least(self, pairs: NDArray[np.int64]) -> NDArray[np.float64]:
        """Per pair: the smallest certified figure so far in its class (inf: none yet)."""
        best = np.array([np.inf if v is None else v for v in self.out.minimum.values()])
        return best[self._class[pairs]]

    def _lower_measured(self, a: Probe, b: Probe, pairs: NDArray[np.int64],
                        m: NDArray[np.float64], keep: float):
        """:meth:`_lower` over a -> b, the pairs not good enough measured exactly at both
        ends and tried again."""
        lb, ok = self._lower(a, b, pairs, m, keep)
        if not ok.all():
            bad = pairs[~ok]
            self._measure(a, bad)
            self._measure(b, bad)
            lb, ok = self._lower(a, b, pairs, m, keep)
        return lb, ok

    @staticmethod
    def _contact(p: Probe, pairs: NDArray[np.int64]) -> NDArray[np.bool_]:
        """Which of ``pairs`` are in contact at a probe that is one of the validator's
        samples."""
        if not p.sampled:
            return np.zeros(len(pairs), dtype=bool)
        return p.exact[pairs] & (p.dist[pairs] <= 0.0)

    def _bounded(self, a: Probe, b: Probe, pairs: NDArray[np.int64], movers: Movers,
                 dq: NDArray[np.float64], lengths: tuple[float, ...], keep: float,
                 least: NDArray[np.float64] | None = None):
        """The pairs' lower bounds over a -> b and which are good enough (see
        :meth:`_bounded_many`)."""
        return self._bounded_many([(a, b, pairs, dq, lengths, keep, least)], movers)[0]

    def _bounded_many(self, items: list, movers: Movers) -> list:
        """For moves a -> b, items (a, b, pairs, dq, lengths, keep, least) (``dq``: the
        joints' path lengths, ``lengths``: the cable segments' shortest), all bounded at
        once: per item the pairs' lower bounds and which are good enough (two links of one
        robot also bounded by their relative motion); the pairs not good enough on their
        boxes measured exactly at both ends and tried again; with ``least`` (per pair,
        or None), good enough only at least that."""
        union = np.unique(np.concatenate([it[2] for it in items]))
        moves = self._pair_moves([it[0] for it in items], np.array([it[3] for it in items]),
                                 np.array([it[4] for it in items]), movers, union)
        out = []
        for k, (a, b, pairs, _, _, keep, least) in enumerate(items):
            m = moves[k, np.searchsorted(union, pairs)]
            lb, ok = self._lower_measured(a, b, pairs, m, keep)
            if least is not None:
                ok &= lb >= least
            out.append((lb, ok))
        return out

    # --- intervals -----------------------------------------------------------------
    def interval(self, a: Probe, b: Probe, movers: Movers) -> None:
        """Certify the move a -> b between two consecutive re-check times (``b.context``
        is the interval's: a is measured in it again when it differs)."""
        self.out.intervals += 1
        if a.context != b.context:
            a = self.probe(a.t, a.q, b.context)  # (still the sample a)
        self._interval(a, b, movers, b.pairs, 0)

    def run(self, probes: list[Probe], movers: Callable[[tuple, tuple], Movers]) -> None:
        """Certify the moves between consecutive probes (the validator's samples, each
        probed in its own context; ``movers(context_a, context_b)``: who moves the tool,
        slider and source between samples of those contexts).

        The samples are taken in runs of moves in one context (a move's context is
        its end's). Over a run the pairs are bounded from its two ends with the
        joints' path lengths summed over its moves; those not bounded well enough are
        bounded over the two halves of the run, from the sample in its middle, and so
        on down to single moves (:meth:`interval`'s bounds and splitting). Pairs far
        apart are so bounded once per run or half-run instead of at every sample."""
        if len(probes) < 2:
            return
        q = np.array([p.q for p in probes])
        steps = np.abs(np.diff(q, axis=0))  # (one-axis revolute and prismatic joints)
        path = np.vstack([np.zeros(q.shape[1]), np.cumsum(steps, axis=0)])
        lengths = self._lengths_of([p.cable for p in probes])
        self.out.intervals += len(probes) - 1
        k = 1
        while k < len(probes):
            ctx = probes[k].context
            e = k
            while e + 1 < len(probes) and e + 1 - k < RUN and probes[e + 1].context == ctx:
                e += 1
            first = probes[k - 1]
            if first.context != ctx:  # the run's first sample measured in its context
                first = self.probe(first.t, first.q, ctx, lazy=True)
            pairs = probes[e].pairs  # (every probe of one context checks the same pairs)
            self._boxes([first, *probes[k:e + 1]])
            self._gaps(first, pairs)
            self._gaps(probes[e], pairs)
            run: dict[int, Probe | None] = dict.fromkeys(range(k - 1, e + 1))
            run[k - 1], run[e] = first, probes[e]
            edge = movers(probes[k - 1].context, ctx)
            inner = movers(ctx, ctx)
            self._run(run, probes, k - 1, e, pairs, path, lengths, edge, inner)
            for s in range(k - 1, e):  # done with: free their measurements
                probes[s].dist = probes[s].exact = probes[s].frames = probes[s].boxes = None
            k = e + 1

    def _run(self, run: dict, probes: list[Probe], start: int, end: int, pairs, path,
             lengths, edge: Movers, inner: Movers) -> None:
        """Certify the pairs ``pairs`` over the samples start..end of a run (``run``: its
        probes by sample, those measured so far; ``edge``: the movers of a range holding
        the run's first move, ``inner``: of the others), range by range: all ranges of
        one size bounded at once, the pairs not bounded well enough over a range passed
        on to its two halves, down to parts of at most :data:`LEAVES` moves, which are
        bounded move by move, all parts at once (:meth:`_leaves`)."""
        ranges, parts = [(start, end, pairs)], []
        while ranges:
            wide = [r for r in ranges if r[1] - r[0] > LEAVES]
            parts += [r for r in ranges if r[1] - r[0] <= LEAVES]
            ranges = []
            if not wide:
                break
            # a range is enough for a pair it keeps ``within`` apart, or farther than the
            # smallest certified so far in the pair's class (which it then cannot change)
            by_movers: dict[Movers, list[int]] = {}
            for x, (i, _, _) in enumerate(wide):
                by_movers.setdefault(_union(edge, inner) if i == start else inner,
                                     []).append(x)
            found: list = [None] * len(wide)
            for movers, xs in by_movers.items():
                items = [(run[i], run[j], ps, path[j] - path[i],
                          lengths[i:j + 1].min(axis=0), KEEP,
                          np.minimum(self._least(ps), self.within))
                         for i, j, ps in (wide[x] for x in xs)]
                for x, res in zip(xs, self._bounded_many(items, movers), strict=True):
                    found[x] = res
            for (i, j, ps), (lb, ok) in zip(wide, found, strict=True):
                self._record(ps[ok], lb[ok], [run[i].t, run[j].t])
                rest = ps[~ok]
                if len(rest) == 0:
                    continue
                mid = (i + j) // 2
                if run[mid] is None:
                    run[mid] = probes[mid]
                self._gaps(run[mid], rest)
                ranges += [(i, mid, rest), (mid, j, rest)]
        groups = []
        for i, j, ps in sorted(parts, key=lambda r: r[0]):
            if i == start:  # the run's first move: its movers are the edge's
                if run[i + 1] is None:
                    run[i + 1] = probes[i + 1]
                self._gaps(run[i + 1], ps)
                self._interval(run[i], run[i + 1], edge, ps, 0)
                i += 1
            if i < j:
                groups.append((i, j, ps))
        if groups:
            self._leaves(run, probes, groups, lengths, inner)

    def _leaves(self, run: dict, probes: list[Probe], groups: list, lengths,
                movers: Movers) -> None:
        """The single moves between samples i..j of a run for the pairs ``pairs``, per
        group (i, j, pairs) (in the order of the samples; no two share a move), all
        bounded at once; those not good enough as in :meth:`interval` (measured exactly,
        split)."""
        seqs = []
        for i, j, ps in groups:
            seq = []
            for k in range(i, j + 1):
                if run[k] is None:
                    run[k] = probes[k]
                self._gaps(run[k], ps, exact=False)
                seq.append(run[k])
            seqs.append(seq)
        # the groups of one pair set (a range's halves) bounded at once
        by_pairs: dict[bytes, list[int]] = {}
        for x, (_, _, ps) in enumerate(groups):
            by_pairs.setdefault(ps.tobytes(), []).append(x)
        moved: list = [None] * len(groups)
        for xs in by_pairs.values():
            starts = [p for x in xs for p in seqs[x][:-1]]  # the groups' moves, in order
            q = np.array([p.q for p in starts])
            ends = np.array([p.q for x in xs for p in seqs[x][1:]])
            shortest = np.concatenate([np.minimum(lengths[i:j], lengths[i + 1:j + 1])
                                       for i, j, _ in (groups[x] for x in xs)])
            m = self._pair_moves(starts, np.abs(ends - q), shortest, movers, groups[xs[0]][2])
            row = 0
            for x in xs:
                n = len(seqs[x]) - 1
                moved[x] = m[row:row + n]
                row += n
        items = []
        for (_, _, pairs), seq, m in zip(groups, seqs, moved, strict=True):
            items += self._leaf_moves(seq, pairs, m)
        self._settle(items, movers)

    def _leaf_moves(self, seq: list[Probe], pairs: NDArray[np.int64],
                    m: NDArray[np.float64]) -> list:
        """The moves between the probes ``seq`` for the pairs ``pairs``, which together
        move at most ``m`` (moves, pairs) over them: the bounds good enough noted, items
        for :meth:`_settle` for the others."""
        # a pair's distance at a sample is at least its bound at the one before less how
        # far it can move in between: measured exactly only where that (and its boxes)
        # leave it under ``within``
        for x, p in enumerate(seq):
            if x:
                d, e = p.dist[pairs], p.exact[pairs]
                p.dist[pairs] = np.where(e, d, np.maximum(d, seq[x - 1].dist[pairs] - m[x - 1]))
            self._gaps(p, pairs)

        def bounds():
            D = np.array([p.dist[pairs] for p in seq])
            E = np.array([p.exact[pairs] for p in seq])
            C = E & (D <= 0.0)  # in contact at a sample
            return self._lower_of(D[:-1], D[1:], E[:-1], E[1:], C[:-1] | C[1:], m, KEEP,
                                  self._least(pairs))

        lb, ok = bounds()
        if not ok.all():  # measure those exactly at both ends and try again
            for k in range(len(seq)):
                bad = np.zeros(len(pairs), dtype=bool)
                if k > 0:
                    bad |= ~ok[k - 1]
                if k < len(ok):
                    bad |= ~ok[k]
                if bad.any():
                    self._measure(seq[k], pairs[bad])
            lb, ok = bounds()
        self._record(pairs, np.where(ok, lb, np.inf), [p.t for p in seq])
        return [(seq[k], seq[k + 1], pairs[~ok[k]], lb[k][~ok[k]], ok[k][~ok[k]], 0)
                for k in np.flatnonzero(~ok.all(axis=1)).tolist()]

    def _interval(self, a: Probe, b: Probe, movers: Movers, pairs: NDArray[np.int64],
                  depth: int) -> None:
        """Certify the pairs ``pairs`` over one straight move a -> b (known at both
        ends), split at its middle while not good enough."""
        keep = KEEP if depth < KEEP_DEPTH else 0.0
        lb, ok = self._bounded(a, b, pairs, movers, self.chain.step(a.q, b.q),
                               tuple(np.minimum(self.lengths(a.cable), self.lengths(b.cable))),
                               keep)
        self._settle([(a, b, pairs, lb, ok, depth)], movers)

    def _settle(self, items: list, movers: Movers) -> None:
        """Moves a -> b with their pairs' bounds: items (a, b, pairs, lb, ok, depth)
        (``ok``: good enough, at ``depth`` halvings). Note the bounds good enough; split
        each move at its middle for the others (up to :data:`MAX_DEPTH` halvings) and
        bound all the halves at once, one depth after the other; at the last depth note
        the bounds and list those not above zero as not certified."""
        while items:
            halves = []
            for a, b, pairs, lb, ok, depth in items:
                if not ok.all() and depth < MAX_DEPTH:
                    self.out.splits += 1
                    rest = pairs[~ok]
                    self._record(pairs[ok], lb[ok], [a.t, b.t])
                    mid = self.probe((a.t + b.t) / 2.0, (a.q + b.q) / 2.0, b.context,
                                     pairs=rest)
                    mid.sampled = False
                    halves += [(a, mid, rest, depth + 1), (mid, b, rest, depth + 1)]
                else:
                    self._finish(a, b, pairs, lb)
            items = self._halves(halves, movers)

    def _halves(self, halves: list, movers: Movers) -> list:
        """Bound the moves (a, b, pairs, depth) all at once, as :meth:`_bounded` would one
        by one; items for :meth:`_settle`."""
        if not halves:
            return []
        items = [(a, b, pairs, self.chain.step(a.q, b.q),
                  np.minimum(self.lengths(a.cable), self.lengths(b.cable)),
                  KEEP if depth < KEEP_DEPTH else 0.0, None) for a, b, pairs, depth in halves]
        return [(a, b, pairs, lb, ok, depth) for (a, b, pairs, depth), (lb, ok)
                in zip(halves, self._bounded_many(items, movers), strict=True)]

    def _finish(self, a: Probe, b: Probe, pairs: NDArray[np.int64],
                lb: NDArray[np.float64]) -> None:
        """Note the pairs' final bounds over a -> b; list those not above zero (and not
        in contact at a sample) as not certified."""
        self._record(pairs, lb, [a.t, b.t])
        contact = self._contact(a, pairs) | self._contact(b, pairs)
        for i in np.flatnonzero((lb <= 0.0) & ~contact):
            k = int(pairs[i])
            run = (CLEARANCE_CLASSES[self._class[k]], self._names[self._pa[k]],
                   self._names[self._pb[k]])
            last = self.out.uncertified[-1] if self.out.uncertified else None
            if last is not None and last[2:] == run and abs(last[1] - a.t) < 1e-12:
                self.out.uncertified[-1] = (last[0], b.t, *run)  # one run of intervals
            else:
                self.out.uncertified.append((a.t, b.t, *run))

    def _record(self, pairs: NDArray[np.int64], lb: NDArray[np.float64],
                times: list[float]) -> None:
        """Note the pairs' bounds in their classes' minima: ``lb`` (K, pairs) over the K
        moves between ``times`` (K + 1), or (pairs,) over one; inf: nothing to note."""
        if len(pairs) == 0:
            return
        lb = lb.reshape(-1, len(pairs))
        better = lb.min(axis=0) < self._least(pairs)  # (only those can change a figure)
        if not better.any():
            return
        pairs, lb = pairs[better], lb[:, better]
        cls = self._class[pairs]
        for c in np.unique(cls).tolist():
            k, x = np.unravel_index(np.argmin(np.where(cls == c, lb, np.inf)), lb.shape)
            if np.isfinite(lb[k, x]):
                self._note(CLEARANCE_CLASSES[c], float(lb[k, x]), int(pairs[x]), times[k],
                           times[k + 1])

    def _note(self, cls: str, lb: float, pair: int, t_a: float, t_b: float) -> None:
        best = self.out.minimum.get(cls)
        if best is None or lb < best:
            self.out.minimum[cls] = lb
            self.out.where[cls] = (self._names[self._pa[pair]], self._names[self._pb[pair]],
                                   t_a, t_b)


def _union(a: Movers, b: Movers) -> Movers:
    """Who moves the bodies over moves of both ``a`` and ``b``."""
    tool: dict[str, float] = {}
    for arm, r in (*a.tool, *b.tool):
        tool[arm] = max(tool.get(arm, 0.0), r)
    return Movers(tuple(sorted(tool.items())), a.slider_arm or b.slider_arm,
                  a.source_arm or b.source_arm)
