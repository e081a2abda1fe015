"""Straight-line Cartesian moves of a TCP through IK steps (approach, depart, lift)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from tamp_tether.errors import PlanningFailed
from tamp_tether.geometry import Mat4
from tamp_tether.motion.paths import first_collision
from tamp_tether.world.collision import Scene
from tamp_tether.world.ik import IKOptions, PoseTarget
from tamp_tether.world.world import World


@dataclass(frozen=True)
class CartesianOptions:
    """Attributes:
    step: TCP step along the line [m].
    rot_step: TCP rotation per step [rad] (when the orientation changes).
    max_joint_step: Largest joint change allowed between two steps [rad].
    recheck_step: Joint resolution of the dense re-check of the whole line [rad].
    """

    step: float = 0.01
    rot_step: float = 0.05
    max_joint_step: float = 0.15
    recheck_step: float = 0.005


class CartesianFailed(PlanningFailed):
    def __init__(self, why: str, sample: int) -> None:
        super().__init__(f"{why} at step {sample}")
        self.why, self.sample = why, sample


def cartesian_line(world: World, q_start: NDArray[np.float64], arm: str, T_end: Mat4,
                   scene: Scene, options: CartesianOptions | None = None,
                   check_last: bool = True,
                   constraint: Callable[[NDArray[np.float64]], bool] | None = None,
                   ) -> NDArray[np.float64]:
    """Joint path (K, 6) moving the TCP of ``arm`` on a straight line to ``T_end``,
    its orientation turning at constant rate about one axis (SLERP) from the start's
    to the end's. ``constraint`` (True: allowed) is checked on the dense re-check.

    Raises:
        CartesianFailed: an IK step failed, jumped, or collided.
    """
    opt = options or CartesianOptions()
    kin = world.kin
    a = kin.arms[arm]
    T0 = kin.tcp_pose(q_start, arm)
    dist = float(np.linalg.norm(T_end[:3, 3] - T0[:3, 3]))
    w = pin.log3(T0[:3, :3].T @ T_end[:3, :3])  # rotation vector, start frame
    angle = float(np.linalg.norm(w))
    n = max(1, math.ceil(dist / opt.step), math.ceil(angle / opt.rot_step))
    q = np.array(q_start, dtype=float, copy=True)
    path = [q[a.q_index].copy()]
    ik_opt = IKOptions(max_iterations=30)
    for k in range(1, n + 1):
        s = k / n
        T = np.array(T_end, copy=True)
        T[:3, 3] = T0[:3, 3] + s * (T_end[:3, 3] - T0[:3, 3])
        if k < n:
            T[:3, :3] = T0[:3, :3] @ pin.exp3(s * w)
        res = world.ik.solve(q, [PoseTarget(a.tcp_frame, T)], [arm], ik_opt)
        if not res.converged:
            raise CartesianFailed(f"no IK (residual {res.position_error * 1000:.1f} mm)", k)
        if np.max(np.abs(res.q[a.q_index] - q[a.q_index])) > opt.max_joint_step:
            raise CartesianFailed("joint jump", k)
        q = res.q
        if (k < n or check_last) and world.collision.in_collision(q, scene):
            c = world.collision.contacts(q, scene, arm)
            raise CartesianFailed(f"collision {c[0] if c else ''}".strip(), k)
        path.append(q[a.q_index].copy())
    out = np.array(path)
    if check_last:
        # between IK steps the joints move up to max_joint_step: re-check densely
        bad = first_collision(world, q_start, arm, out, scene, opt.recheck_step, constraint)
        if bad is not None:
            raise CartesianFailed("collision (or constraint) between IK steps", bad)
    return out
