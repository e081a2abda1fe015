"""Free moves of one arm with OMPL's RRT-Connect and path simplification.

The validity checker is the World's collision query with the scene of the move
(e.g. the held tool attached to the hand); the returned path is re-checked at a
finer resolution than OMPL's, independently of OMPL's motion validator.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tamp_tether.motion.paths import first_collision
from tamp_tether.world.collision import Scene
from tamp_tether.world.world import World

log = logging.getLogger(__name__)
_seeded: list[int] = []


@dataclass(frozen=True)
class MotionOptions:
    """Attributes:
    time_limit: Planning time per query [s].
    resolution: OMPL state validity checking resolution (fraction of the space extent).
    recheck_step: Joint step of the independent re-check [rad].
    simplify_time: Time for path simplification [s].
    """

    time_limit: float = 2.0
    resolution: float = 0.005
    recheck_step: float = 0.005
    simplify_time: float = 0.2


class MotionFailed(Exception):
    """A free move could not be planned (why says what)."""

    def __init__(self, why: str) -> None:
        super().__init__(why)
        self.why = why


def seed_ompl(seed: int) -> None:
    """Seed OMPL's global RNG: possible once per process (later calls are ignored)."""
    from ompl import util as ou

    if not _seeded:
        ou.setLogLevel(ou.LOG_ERROR)
        ou.RNG.setSeed(int(seed) + 1)  # OMPL treats seed 0 as "pick one"
        _seeded.append(seed)


def plan_free_move(world: World, q_start: NDArray[np.float64], arm: str,
                   q_goal_arm: NDArray[np.float64], scene: Scene,
                   options: MotionOptions | None = None,
                   constraint: Callable[[NDArray[np.float64]], bool] | None = None,
                   ) -> NDArray[np.float64]:
    """Collision-free joint path (K, 6) of ``arm`` from q_start to q_goal_arm.

    ``constraint`` is a path constraint on the full configuration (True: allowed),
    e.g. a limit on the held tool's orientation; it is part of state validity and
    of the re-check.

    Raises:
        MotionFailed: the start or goal collides, or no path within the time limit.
    """
    from ompl import base as ob
    from ompl import geometric as og

    opt = options or MotionOptions()
    a = world.kin.arms[arm]
    idx = a.q_index
    q = np.array(q_start, dtype=float, copy=True)
    qa0 = q[idx].copy()
    qa1 = np.asarray(q_goal_arm, dtype=float)
    for name, qa in (("start", qa0), ("goal", qa1)):
        q[idx] = qa
        if world.collision.in_collision(q, scene):
            c = world.collision.contacts(q, scene)
            raise MotionFailed(f"{name} configuration collides ({c[0] if c else '?'})")
        if constraint is not None and not constraint(q):
            raise MotionFailed(f"{name} configuration violates the path constraint")
    if np.max(np.abs(qa1 - qa0)) < 1e-9:
        return np.array([qa0, qa1])
    # straight line first: most short moves need no search
    straight = np.array([qa0, qa1])
    if first_collision(world, q_start, arm, straight, scene, opt.recheck_step,
                       constraint) is None:
        return straight

    n = len(idx)
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(a.lower[i]))
        bounds.setHigh(i, float(a.upper[i]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    buf = q.copy()
    collision = world.collision

    def valid(s) -> bool:
        for i in range(n):
            buf[idx[i]] = s[i]
        return not collision.in_collision(buf, scene) and (constraint is None
                                                            or bool(constraint(buf)))

    si.setStateValidityChecker(valid)
    si.setStateValidityCheckingResolution(opt.resolution)
    si.setup()
    ss = og.SimpleSetup(si)
    start, goal = space.allocState(), space.allocState()
    for i in range(n):
        start[i] = float(qa0[i])
        goal[i] = float(qa1[i])
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(og.RRTConnect(si))
    solved = ss.solve(opt.time_limit)
    if not ss.haveExactSolutionPath():
        raise MotionFailed(f"RRT-Connect found no path in {opt.time_limit:.1f} s ({solved})")

    def states(p) -> NDArray[np.float64]:
        return np.array([[p.getState(k)[i] for i in range(n)] for k in range(p.getStateCount())])

    raw = states(ss.getSolutionPath())
    ss.simplifySolution(opt.simplify_time)
    path = states(ss.getSolutionPath())
    bad = first_collision(world, q_start, arm, path, scene, opt.recheck_step, constraint)
    if bad is None:
        return path
    # the shortcuts passed OMPL's coarser check only: fall back to the raw path
    bad_raw = first_collision(world, q_start, arm, raw, scene, opt.recheck_step, constraint)
    if bad_raw is None:
        return raw
    raise MotionFailed(f"path collides or violates the path constraint at re-check sample "
                       f"{bad_raw} (simplified: {bad})")
