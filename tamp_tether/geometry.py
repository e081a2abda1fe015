"""Pose helpers. Poses are 4x4 homogeneous matrices named ``T_a_b``: the pose
of frame b expressed in frame a, so ``p_a = T_a_b @ p_b``."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Mat4 = NDArray[np.float64]


def rpy_matrix(rpy: tuple[float, float, float] | NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation from roll, pitch, yaw [rad] (URDF convention: R = Rz(y) Ry(p) Rx(r))."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_rpy(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Inverse of :func:`rpy_matrix` (yaw-pitch-roll extraction) [rad]."""
    p = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    if abs(np.cos(p)) < 1e-9:
        return np.array([0.0, p, np.arctan2(-R[0, 1], R[1, 1])])
    return np.array([np.arctan2(R[2, 1], R[2, 2]), p, np.arctan2(R[1, 0], R[0, 0])])


def pose(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> Mat4:
    """4x4 pose from a translation [m] and roll-pitch-yaw [rad]."""
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(rpy)
    T[:3, 3] = xyz
    return T


def inv(T: Mat4) -> Mat4:
    """Inverse of a rigid transform."""
    Ti = np.eye(4)
    Ti[:3, :3] = T[:3, :3].T
    Ti[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return Ti


def axis_angle(axis, angle: float) -> NDArray[np.float64]:
    """Rotation by ``angle`` [rad] about ``axis`` (any length > 0; Rodrigues)."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def rotation_angle(R: NDArray[np.float64]) -> float:
    """Angle [rad] of a rotation matrix."""
    c = (np.trace(R) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def pose_error(T_a: Mat4, T_b: Mat4) -> tuple[float, float]:
    """(position error [m], orientation error [rad]) between two poses."""
    dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    return dp, rotation_angle(T_a[:3, :3].T @ T_b[:3, :3])


def segment_pose(p0: NDArray[np.float64], p1: NDArray[np.float64]) -> tuple[Mat4, float]:
    """Pose of a capsule whose axis (local z) joins p0 to p1, and its half length [m].

    Written with scalar arithmetic: it runs once per cable segment per collision
    query, where numpy's per-call overhead would dominate.
    """
    x0, y0, z0 = float(p0[0]), float(p0[1]), float(p0[2])
    dx, dy, dz = float(p1[0]) - x0, float(p1[1]) - y0, float(p1[2]) - z0
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    cx, cy, cz = x0 + dx / 2, y0 + dy / 2, z0 + dz / 2
    if n < 1e-12:
        return np.array(((1.0, 0.0, 0.0, cx), (0.0, 1.0, 0.0, cy), (0.0, 0.0, 1.0, cz),
                         (0.0, 0.0, 0.0, 1.0))), 0.0
    zx, zy, zz = dx / n, dy / n, dz / n
    # x axis = normalize(a x z) with a = e_x, or e_y when z is close to e_x
    if abs(zx) < 0.9:
        ax, ay, az = 0.0, -zz, zy
    else:
        ax, ay, az = zz, 0.0, -zx
    m = math.sqrt(ax * ax + ay * ay + az * az)
    ax, ay, az = ax / m, ay / m, az / m
    # one array from nested tuples: half the time of filling an identity in place
    return np.array(((ax, zy * az - zz * ay, zx, cx),
                     (ay, zz * ax - zx * az, zy, cy),
                     (az, zx * ay - zy * ax, zz, cz),
                     (0.0, 0.0, 0.0, 1.0))), n / 2.0


def trim_segment(p0: NDArray[np.float64], p1: NDArray[np.float64], t0: float,
                 t1: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The segment p0 -> p1 shortened by t0 at p0 and t1 at p1 [m] (collapsed to its
    midpoint when shorter than t0 + t1)."""
    d = p1 - p0
    n = norm(d)
    if n <= t0 + t1:
        m = (p0 + p1) / 2
        return m, m
    u = d / n
    return p0 + t0 * u, p1 - t1 * u


def angle_between(u: NDArray[np.float64], v: NDArray[np.float64]) -> float:
    """Angle [rad] between two vectors (0 for a zero vector)."""
    c = float(np.dot(u, v)) / (norm(u) * norm(v) + 1e-12)
    return math.acos(max(-1.0, min(1.0, c)))


def norm(v: NDArray[np.float64]) -> float:
    """Euclidean norm of a vector, bit for bit ``np.linalg.norm(v)`` (which is
    ``sqrt(v.dot(v))`` for a real vector) without its checks: a fifth of the time
    (the cable checks take a million a minute)."""
    if v.__class__ is not np.ndarray or v.ndim != 1 or v.dtype is not _F64:
        v = np.asarray(v, dtype=float).ravel()
    return math.sqrt(v.dot(v))


_F64 = np.dtype(np.float64)


def joint_arclength(path: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cumulative length of a joint path (K, n), measured as the largest joint change
    of each piece [rad]; starts at 0."""
    steps = np.max(np.abs(np.diff(path, axis=0)), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def along_joint_path(path: NDArray[np.float64], fractions) -> NDArray[np.float64]:
    """Points of the joint polyline at the given fractions of its
    :func:`joint_arclength` (0 = first row, 1 = last)."""
    d = joint_arclength(path)
    f = np.asarray(fractions, dtype=float)
    if d[-1] <= 0.0:
        return np.repeat(path[:1], len(f), axis=0)
    return np.column_stack([np.interp(f * d[-1], d, path[:, j]) for j in range(path.shape[1])])


def point_segment_distance(p: NDArray[np.float64], a: NDArray[np.float64],
                           b: NDArray[np.float64]) -> float:
    """Distance [m] from point p to the segment a -> b."""
    d = b - a
    s = float(np.clip(np.dot(p - a, d) / (np.dot(d, d) + 1e-12), 0.0, 1.0))
    return float(np.linalg.norm(a + s * d - p))


def hull_2d(pts: NDArray[np.float64]) -> NDArray[np.float64]:
    """Convex hull (counter-clockwise) of 2-D points, Andrew's monotone chain."""
    p = sorted(map(tuple, np.round(pts, 12)))
    if len(p) <= 2:
        return np.array(p)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for q in p:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 0:
            lower.pop()
        lower.append(q)
    upper: list = []
    for q in reversed(p):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 0:
            upper.pop()
        upper.append(q)
    return np.array(lower[:-1] + upper[:-1])
