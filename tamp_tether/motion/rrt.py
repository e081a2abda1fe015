"""Free moves of one arm with OMPL's RRT-Connect and path simplification.

The validity checker is the World's collision query with the scene of the move
(e.g. the held tool attached to the hand); the returned path is re-checked at a
finer resolution than OMPL's, independently of OMPL's motion validator.

Determinism: every query owns its randomness and its budget. OMPL gives each
random number generator it creates the next seed of one process-wide sequence;
re-seeding that sequence right before a query (with a seed derived from the
solve's seed, the arm and the query's end configurations) makes the query's
sampler, planner and simplifier draw the same numbers whatever ran before in the
process. RRT-Connect and the simplifier stop after a number of iterations, not
after a time, so the answer does not depend on the machine's speed or load; the
run's wall-clock cap (:mod:`tamp_tether.deadline`) only ends a run.
"""

from __future__ import annotations

import hashlib
import logging
import struct
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tamp_tether import deadline
from tamp_tether.errors import PlanningFailed
from tamp_tether.motion.paths import first_collision
from tamp_tether.world.collision import Scene
from tamp_tether.world.world import World

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class MotionOptions:
    """Attributes:
    max_iterations: RRT-Connect iterations per query (its termination condition
        is asked once per iteration).
    resolution: OMPL state validity checking resolution (fraction of the space extent).
    recheck_step: Joint step of the independent re-check [rad].
    simplify_iterations: Budget of the path simplifier (termination-condition calls).
    seed: The solve's seed; each query's own seed is derived from it and the query.
    """

    max_iterations: int = 20000
    resolution: float = 0.005
    recheck_step: float = 0.005
    simplify_iterations: int = 200
    seed: int = 0


class MotionFailed(PlanningFailed):
    """A free move could not be planned (why says what)."""

    def __init__(self, why: str) -> None:
        super().__init__(why)
        self.why = why


def query_seed(seed: int, arm: str, qa0: NDArray[np.float64], qa1: NDArray[np.float64]) -> int:
    """The OMPL seed of one query: a hash of the solve's seed, the arm and the end
    configurations (bit for bit), in [1, 2^31) (OMPL reads 0 as "pick one")."""
    h = hashlib.blake2b(digest_size=8)
    h.update(struct.pack("<Q", int(seed) & 0xFFFFFFFFFFFFFFFF))
    h.update(arm.encode())
    h.update(np.ascontiguousarray(qa0, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(qa1, dtype=np.float64).tobytes())
    return int.from_bytes(h.digest(), "little") % (2**31 - 1) + 1


def _reseed_ompl(seed: int) -> None:
    """Restart OMPL's seed sequence at ``seed`` (it logs an error when generators
    exist already; that is the point here, so the message is silenced)."""
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed)
    ou.setLogLevel(ou.LOG_ERROR)


class _Budget:
    """OMPL termination condition: true after ``n`` calls, or when the run's
    wall-clock cap has passed (then :attr:`capped`)."""

    def __init__(self, n: int) -> None:
        self.left = n
        self.capped = False

    def __call__(self) -> bool:
        self.left -= 1
        if self.left % 64 == 0 and deadline.expired():
            self.capped = True
        return self.left < 0 or self.capped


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
        MotionFailed: the start or goal collides, or no path within the iteration budget.
        PlanningTimeout: the run's wall-clock cap passed during the search.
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
            c = world.collision.contacts(q, scene, arm)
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

    _reseed_ompl(query_seed(opt.seed, arm, qa0, qa1))  # before any OMPL object exists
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
    budget = _Budget(opt.max_iterations)
    solved = ss.solve(ob.PlannerTerminationCondition(budget))
    if budget.capped:
        deadline.check(f"a free move of {arm} (RRT-Connect)")
    if not ss.haveExactSolutionPath():
        raise MotionFailed(f"RRT-Connect found no path in {opt.max_iterations} iterations "
                           f"({solved})")

    def states(p) -> NDArray[np.float64]:
        return np.array([[p.getState(k)[i] for i in range(n)] for k in range(p.getStateCount())])

    raw = states(ss.getSolutionPath())
    simplify = _Budget(opt.simplify_iterations)
    ss.simplifySolution(ob.PlannerTerminationCondition(simplify))
    log.debug("RRT-Connect %s: %d iterations, %d states; simplifier %d calls", arm,
              opt.max_iterations - budget.left, len(raw), opt.simplify_iterations - simplify.left)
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
