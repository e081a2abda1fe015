"""Joint paths and their dense re-check."""

from __future__ import annotations

import itertools
from collections.abc import Callable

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


def first_collision(world: World, q_base: NDArray[np.float64], arm: str,
                    path: NDArray[np.float64], scene: Scene,
                    max_step: float = 0.01,
                    constraint: Callable[[NDArray[np.float64]], bool] | None = None,
                    ) -> int | None:
    """Index (in the densified path) of the first colliding configuration (or the
    first one violating ``constraint``), or None.

    Args:
        q_base: Full configuration; the arm's joints are taken from ``path``.
        path: (K, 6) joint path of ``arm``.
        max_step: Re-check resolution [rad].
        constraint: Path constraint on the full configuration (True: allowed).
    """
    idx = world.kin.arms[arm].q_index
    q = np.array(q_base, dtype=float, copy=True)
    for k, qa in enumerate(densify(path, max_step)):
        q[idx] = qa
        if world.collision.in_collision(q, scene) or (constraint is not None
                                                       and not constraint(q)):
            return k
    return None


def path_length(path: NDArray[np.float64]) -> float:
    """Sum of joint-space segment lengths [rad]."""
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))) if len(path) > 1 else 0.0
