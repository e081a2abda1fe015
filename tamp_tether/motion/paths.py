"""Joint paths and their dense re-check."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from tamp_tether.world.collision import Scene
from tamp_tether.world.world import World


def densify(path: NDArray[np.float64], max_step: float) -> NDArray[np.float64]:
    """Insert waypoints so no joint moves more than ``max_step`` [rad] between two."""
    out = [path[0]]
    for a, b in itertools.pairwise(path):
        n = max(1, int(np.ceil(np.max(np.abs(b - a)) / max_step)))
        for k in range(1, n + 1):
            out.append(a + (b - a) * (k / n))
    return np.array(out)


#: Where a body the moving arm moves comes within NEAR_MARGIN [m] of a contact, the
#: steps beside that configuration are checked again every FINE_STEP [rad]: a shallow
#: graze between two checks (a wrist link passing 0.016-0.03 mm inside the forearm's
#: box between two 5 mrad checks, found by the validator on Table I task ii) is
#: found there.
FINE_STEP = 0.001
NEAR_MARGIN = 0.002


def first_collision(world: World, q_base: NDArray[np.float64], arm: str,
                    path: NDArray[np.float64], scene: Scene,
                    max_step: float = 0.01,
                    constraint: Callable[[NDArray[np.float64]], bool] | None = None,
                    ) -> int | None:
    """Index (in the densified path) of the first colliding configuration (or the
    first one violating ``constraint``), or None. Where a body the arm moves comes
    within :data:`NEAR_MARGIN` of a contact, the steps to the configuration's
    neighbours are checked every :data:`FINE_STEP` (a graze there counts at that
    index; bodies that do not move cannot graze between two checks).

    Args:
        q_base: Full configuration; the arm's joints are taken from ``path``.
        path: (K, 6) joint path of ``arm``.
        max_step: Re-check resolution [rad].
        constraint: Path constraint on the full configuration (True: allowed).
    """
    q = np.array(q_base, dtype=float, copy=True)
    return _first_hit(world, (arm,), q, densify(path, max_step), scene, constraint, ends=True)


def move_collides(world: World, q_to: NDArray[np.float64], arm: str,
                  qa_from: NDArray[np.float64], scene: Scene, step: float) -> bool:
    """The straight joint move of ``arm`` from ``qa_from`` to its joints in ``q_to``
    (the other joints as in ``q_to``) hits something strictly between its ends: checked
    every ``step`` [rad], and every :data:`FINE_STEP` beside a configuration (the
    ends too) where a body the arm moves is near a contact. The ends themselves are
    the caller's to check."""
    q_from = np.array(q_to, dtype=float, copy=True)
    q_from[world.kin.arms[arm].q_index] = qa_from
    return moves_collide(world, q_from, q_to, (arm,), scene, step)


def moves_collide(world: World, q_from: NDArray[np.float64], q_to: NDArray[np.float64],
                  arms: Sequence[str], scene: Scene, step: float) -> bool:
    """:func:`move_collides` for the joints of several ``arms`` moving together on one
    straight joint line from ``q_from`` to ``q_to`` (e.g. the master's arm between two
    samples while the slider arm follows); near a contact of a body any of them
    moves, checked every :data:`FINE_STEP`."""
    idx = np.concatenate([world.kin.arms[a].q_index for a in arms])
    a, b = np.asarray(q_from, dtype=float)[idx], np.asarray(q_to, dtype=float)[idx]
    n = max(1, int(np.ceil(np.max(np.abs(b - a)) / step)))
    pts = np.array([a + (b - a) * (k / n) for k in range(n + 1)])
    q = np.array(q_to, dtype=float, copy=True)
    return _first_hit(world, tuple(arms), q, pts, scene, None, ends=False) is not None


def _first_hit(world: World, arms: tuple[str, ...], q: NDArray[np.float64],
               pts: NDArray[np.float64], scene: Scene, constraint, ends: bool) -> int | None:
    """Index of the first of the configurations ``pts`` of the joints of ``arms`` (the
    other joints as in ``q``, which is overwritten) that violates ``constraint``,
    collides (the ends only when ``ends``) or has a graze in a step beside it (checked
    every FINE_STEP where a body an arm moves is within NEAR_MARGIN of a contact);
    None when there is none."""
    idx = np.concatenate([world.kin.arms[a].q_index for a in arms])
    coll = world.collision
    last = len(pts) - 1
    refined: set[int] = set()  # steps (j, j + 1) checked finely
    for k, qa in enumerate(pts):
        q[idx] = qa
        if constraint is not None and not constraint(q):
            return k
        if not coll.near(q, scene, NEAR_MARGIN, arms):
            continue
        if (ends or 0 < k < last) and coll.in_collision(q, scene):
            return k
        for j in (k - 1, k):
            if 0 <= j < last and j not in refined:
                refined.add(j)
                if _grazes(coll, q.copy(), idx, pts[j], pts[j + 1], scene):
                    return k
    return None


def _grazes(coll, q: NDArray[np.float64], idx, a: NDArray[np.float64],
            b: NDArray[np.float64], scene: Scene) -> bool:
    """A configuration strictly between a and b, every FINE_STEP, collides."""
    n = max(2, int(np.ceil(np.max(np.abs(b - a)) / FINE_STEP)))
    for i in range(1, n):
        q[idx] = a + (b - a) * (i / n)
        if coll.in_collision(q, scene):
            return True
    return False


def path_length(path: NDArray[np.float64]) -> float:
    """Sum of joint-space segment lengths [rad]."""
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))) if len(path) > 1 else 0.0
