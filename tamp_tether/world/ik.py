"""Whole-body inverse kinematics over the combined model, with placo.

One call solves several end-effector targets at once (e.g. the master's right
TCP at a grasp pose while the assistant's left TCP holds a position); only the
joints of the named arms move, every other joint is locked at its value in the
warm-start configuration. Joint limits are hard constraints of placo's QP.
The result is re-checked with Pinocchio forward kinematics, independent of
placo's own bookkeeping.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import placo
from numpy.typing import NDArray

from tamp_tether.geometry import Mat4, pose_error
from tamp_tether.world.kinematics import Kinematics

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PoseTarget:
    """Put ``frame`` at ``T_world_frame`` (position and orientation)."""

    frame: str
    T_world_frame: Mat4


@dataclass(frozen=True)
class PositionTarget:
    """Put the origin of ``frame`` at ``p_world`` [m]; orientation free."""

    frame: str
    p_world: NDArray[np.float64]


@dataclass(frozen=True)
class AxisTarget:
    """Put the origin of ``frame`` at ``p_world`` [m] with its local unit ``axis``
    along the world unit ``axis_world``; the rotation about that axis is free
    (e.g. a hand holding a part that is symmetric about the vertical)."""

    frame: str
    p_world: NDArray[np.float64]
    axis: NDArray[np.float64]
    axis_world: NDArray[np.float64]


Target = PoseTarget | PositionTarget | AxisTarget


@dataclass(frozen=True)
class IKOptions:
    """IK settings.

    Attributes:
        max_iterations: QP steps per attempt.
        position_tolerance: Converged when every position error is below this [m].
        orientation_tolerance: ... and every orientation error below this [rad].
        stall_iterations: Abandon an attempt still far from the target (> 1 cm or
            > 0.1 rad) after this many steps.
        restarts: Extra attempts from random configurations of the moving joints
            when the warm start does not converge (needs ``rng``).
    """

    max_iterations: int = 50
    stall_iterations: int = 20
    position_tolerance: float = 1e-4
    orientation_tolerance: float = 1e-3
    restarts: int = 0


@dataclass(frozen=True)
class IKResult:
    """Outcome of one IK call.

    Attributes:
        q: Full configuration (the best found, even when not converged).
        converged: All targets within tolerance.
        position_error: Largest position error over the targets [m].
        orientation_error: Largest orientation error over pose targets [rad].
        iterations: QP steps used, over all attempts.
    """

    q: NDArray[np.float64]
    converged: bool
    position_error: float
    orientation_error: float
    iterations: int


class _Problem:
    """A placo solver set up for one (moving joints, target kinds) signature."""

    def __init__(self, robot: placo.RobotWrapper, joints: list[str], moving: set[str],
                 targets: Sequence[Target]) -> None:
        self.solver = placo.KinematicsSolver(robot)
        self.solver.mask_fbase(True)
        self.solver.enable_joint_limits(True)
        for j in joints:
            if j not in moving:
                self.solver.mask_dof(j)
        self.tasks: list = []  # placo tasks; an AxisTarget adds two
        for t in targets:
            if isinstance(t, PoseTarget):
                task = self.solver.add_frame_task(t.frame, t.T_world_frame)
                task.configure(t.frame, "soft", 1.0, 1.0)
            else:
                task = self.solver.add_position_task(t.frame, t.p_world)
                task.configure(t.frame, "soft", 1.0)
            self.tasks.append(task)
            if isinstance(t, AxisTarget):
                axis = self.solver.add_axisalign_task(t.frame, np.asarray(t.axis, float),
                                                      np.asarray(t.axis_world, float))
                axis.configure(t.frame + "/axis", "soft", 1.0)
                self.tasks.append(axis)
        reg = self.solver.add_regularization_task(1e-6)
        reg.configure("regularization", "soft", 1.0)

    def converged_before_step(self, opt: IKOptions) -> bool:
        """All task errors (as of the last solve) within half the tolerances."""
        for task in self.tasks:
            if isinstance(task, placo.FrameTask):
                if (task.position().error_norm() > 0.5 * opt.position_tolerance
                        or task.orientation().error_norm() > 0.5 * opt.orientation_tolerance):
                    return False
            elif isinstance(task, placo.AxisAlignTask):
                if task.error_norm() > 0.5 * opt.orientation_tolerance:
                    return False
            elif task.error_norm() > 0.5 * opt.position_tolerance:
                return False
        return True

    def far_before_step(self) -> bool:
        """Some task error is still large (> 1 cm or > 0.1 rad)."""
        for task in self.tasks:
            if isinstance(task, placo.FrameTask):
                if task.position().error_norm() > 1e-2 or task.orientation().error_norm() > 0.1:
                    return True
            elif isinstance(task, placo.AxisAlignTask):
                if task.error_norm() > 0.1:
                    return True
            elif task.error_norm() > 1e-2:
                return True
        return False

    def set_targets(self, targets: Sequence[Target]) -> None:
        tasks = iter(self.tasks)
        for t in targets:
            task = next(tasks)
            if isinstance(t, PoseTarget):
                task.T_world_frame = t.T_world_frame
            else:
                task.target_world = t.p_world
            if isinstance(t, AxisTarget):
                next(tasks).targetAxis_world = np.asarray(t.axis_world, float)


@dataclass(eq=False)
class _PlacoModel:
    """placo's robot made from one URDF text, and the solvers set up on it."""

    robot: placo.RobotWrapper
    problems: dict[tuple, _Problem]


#: URDF text -> its placo model, for every :class:`IKSolver` of that URDF in this
#: process. placo keeps a robot (and the solvers on it) in memory after it is dropped:
#: about 2 MiB per robot (measured on 2026-12-25). Without sharing, a process that
#: builds many worlds of the same robots grows without end (the random suite's draw,
#: when it built a world per candidate pose: 2.2 GB for 50 tasks; tests, a bench's
#: runs in one process). Every solve sets the whole state it reads (the
#: configuration, the targets), so sharing changes no answer.
_MODELS: dict[str, _PlacoModel] = {}


class IKSolver:
    """IK on the combined model of a :class:`Kinematics`.

    Holds placo state privately (shared with the other solvers of the same URDF in
    this process, :data:`_MODELS`); each :meth:`solve` call starts from the ``q0`` it
    is given, so calls do not depend on one another.
    """

    def __init__(self, kin: Kinematics) -> None:
        self.kin = kin
        model = _MODELS.get(kin.urdf)
        if model is None:
            robot = placo.RobotWrapper("", placo.Flags.ignore_collisions, kin.urdf)
            model = _MODELS[kin.urdf] = _PlacoModel(robot, {})
        self._robot = model.robot
        names = list(self._robot.joint_names())
        if sorted(names) != sorted(kin.joint_names):
            raise RuntimeError("placo and pinocchio disagree on the joint set")
        # placo q = [floating base (7) | joints]; map our q indices into it.
        self._placo_idx = np.array([self._robot.get_joint_offset(n) for n in kin.joint_names])
        self._problems: dict[tuple, _Problem] = model.problems

    def _problem(self, moving: tuple[str, ...], targets: Sequence[Target]) -> _Problem:
        key = (moving, tuple((type(t).__name__, t.frame) for t in targets))
        p = self._problems.get(key)
        if p is None:
            p = self._problems[key] = _Problem(self._robot, list(self.kin.joint_names),
                                               set(moving), targets)
        return p

    def _errors(self, q: NDArray[np.float64], targets: Sequence[Target]) -> tuple[float, float]:
        poses = self.kin.frame_poses(q, [t.frame for t in targets])
        ep, eo = 0.0, 0.0
        for T, t in zip(poses, targets, strict=True):
            if isinstance(t, PoseTarget):
                dp, do = pose_error(T, t.T_world_frame)
                ep, eo = max(ep, dp), max(eo, do)
            else:
                ep = max(ep, float(np.linalg.norm(T[:3, 3] - t.p_world)))
            if isinstance(t, AxisTarget):
                c = float(T[:3, :3] @ np.asarray(t.axis, float) @ np.asarray(t.axis_world, float))
                eo = max(eo, math.acos(max(-1.0, min(1.0, c))))
        return ep, eo

    def solve(self, q0: NDArray[np.float64], targets: Sequence[Target], arms: Sequence[str],
              options: IKOptions | None = None,
              rng: np.random.Generator | None = None) -> IKResult:
        """Solve for ``targets`` moving only the joints of ``arms``.

        Args:
            q0: Warm start; joints outside ``arms`` keep these values.
            targets: Frame targets (full frame names, e.g. ``master/rarm_tcp``).
            arms: Arm names whose joints may move (``master.rarm``).
            options: Tolerances, iterations, restarts.
            rng: Random generator for restarts.
        """
        opt = options or IKOptions()
        moving = tuple(j for a in arms for j in self.kin.arms[a].joints)
        idx = np.concatenate([self.kin.arms[a].q_index for a in arms])
        lo, hi = self.kin.lower[idx], self.kin.upper[idx]
        problem = self._problem(moving, targets)
        problem.set_targets(targets)
        best: IKResult | None = None
        total = 0
        starts = [np.clip(np.asarray(q0, float), self.kin.lower, self.kin.upper)]
        for attempt in range(1 + (opt.restarts if rng is not None else 0)):
            if attempt > 0:
                s = starts[0].copy()
                s[idx] = rng.uniform(lo, hi)  # type: ignore[union-attr]
                starts.append(s)
            q = self._run(problem, starts[-1], targets, opt)
            total += q[1]
            ep, eo = self._errors(q[0], targets)
            ok = ep <= opt.position_tolerance and eo <= opt.orientation_tolerance
            res = IKResult(q[0], ok, ep, eo, total)
            if best is None or (ep + eo) < (best.position_error + best.orientation_error):
                best = res
            if ok:
                return IKResult(q[0], True, ep, eo, total)
        assert best is not None
        return IKResult(best.q, False, best.position_error, best.orientation_error, total)

    def _run(self, problem: _Problem, q_start: NDArray[np.float64], targets: Sequence[Target],
             opt: IKOptions) -> tuple[NDArray[np.float64], int]:
        robot = self._robot
        pq = robot.state.q
        pq[:7] = (0, 0, 0, 0, 0, 0, 1)
        pq[self._placo_idx] = q_start
        robot.state.q = pq
        robot.update_kinematics()
        it = 0
        for it in range(1, opt.max_iterations + 1):
            problem.solver.solve(True)
            robot.update_kinematics()
            # task errors are those before this step; steps contract near the
            # solution, so the state after it is at least as close
            if problem.converged_before_step(opt):
                break
            if it >= opt.stall_iterations and problem.far_before_step():
                break  # still centimetres away: this start will not converge
        q = np.array(robot.state.q)[self._placo_idx]
        return np.clip(q, self.kin.lower, self.kin.upper), it
