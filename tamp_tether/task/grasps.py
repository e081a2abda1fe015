"""Grasps of the tool for the master's end effector, in the tool frame.

A grasp is ``T_tool_tcp``: the pose of the hand's TCP frame (z = approach, y =
jaw closing axis) in the tool frame.

- Parallel gripper: antipodal pairs on the tool's primitives (opposite box faces,
  diameters of cylinders) or on a mesh (surface samples paired with the opposite
  surface along the inward normal, within a friction cone), rotated about the
  jaw axis, kept when the jaw opens wide enough and the open gripper does not
  collide with any tool shape.
- Suction cup: contact points on flat faces with the approach against the face
  normal, rotated about it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import coal
import numpy as np

from tamp_tether.geometry import Mat4, inv
from tamp_tether.world.shapes import Solid
from tamp_tether.world.world import Tool, World


@dataclass(frozen=True)
class Grasp:
    """One way to hold the tool.

    Attributes:
        index: Position in the grasp list (stable for a given tool and gripper).
        T_tool_tcp: TCP pose in the tool frame.
        width: Jaw opening at contact [m] (0 for suction).
        shape: Name of the tool shape grasped.
    """

    index: int
    T_tool_tcp: Mat4
    width: float
    shape: str


@dataclass(frozen=True)
class GraspOptions:
    """Sampling density and margins.

    Attributes:
        approach_steps: Rotations about the jaw (or suction) axis.
        positions: Contact positions along the longest free extent of a face.
        jaw_clearance: Required jaw opening beyond the object width [m].
        edge_margin: Keep contacts this far inside a face edge [m].
        mesh_samples: Surface samples on a mesh shape.
        friction_cone: Half-angle of the friction cone for antipodal contacts [rad].
    """

    approach_steps: int = 12
    positions: int = 5
    jaw_clearance: float = 0.01
    edge_margin: float = 0.02
    mesh_samples: int = 300
    friction_cone: float = math.radians(15.0)


def _frame(origin, y_axis, z_axis) -> Mat4:
    y = np.asarray(y_axis, float) / np.linalg.norm(y_axis)
    z = np.asarray(z_axis, float) - np.dot(z_axis, y) * y
    z /= np.linalg.norm(z)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = np.cross(y, z), y, z, origin
    return T


def _perpendicular(v: np.ndarray) -> np.ndarray:
    a = np.array([1.0, 0.0, 0.0]) if abs(v[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    p = np.cross(v, a)
    return p / np.linalg.norm(p)


def _rotations_about(axis: np.ndarray, steps: int) -> list[np.ndarray]:
    """Unit vectors perpendicular to ``axis``, evenly spaced."""
    u = _perpendicular(axis)
    w = np.cross(axis, u)
    return [math.cos(a) * u + math.sin(a) * w
            for a in np.linspace(0.0, 2 * math.pi, steps, endpoint=False)]


def _grid(lo: float, hi: float, n: int) -> list[float]:
    if hi <= lo:
        return [(lo + hi) / 2]
    return list(np.linspace(lo, hi, n)) if n > 1 else [(lo + hi) / 2]


def _antipodal_candidates(solid: Solid, jaw_max: float, opt: GraspOptions):
    """(centre, jaw axis, width) triples in the shape's own frame."""
    g = solid.geometry
    if isinstance(g, coal.Box):
        half = np.asarray(g.halfSide)
        for a in range(3):
            width = 2 * half[a]
            if width + opt.jaw_clearance > jaw_max:
                continue
            others = [i for i in range(3) if i != a]
            long_axis = max(others, key=lambda i: half[i])
            for off in _grid(-half[long_axis] + opt.edge_margin,
                             half[long_axis] - opt.edge_margin, opt.positions):
                c = np.zeros(3)
                c[long_axis] = off
                for sign in (1.0, -1.0):
                    axis = np.zeros(3)
                    axis[a] = sign
                    yield c, axis, width
    elif hasattr(g, "tri_indices"):
        yield from _mesh_antipodal_candidates(solid, jaw_max, opt)
    elif isinstance(g, (coal.Cylinder, coal.Capsule)):
        width = 2 * g.radius
        if width + opt.jaw_clearance <= jaw_max:
            half = g.halfLength
            for off in _grid(-half + opt.edge_margin, half - opt.edge_margin, opt.positions):
                for axis in _rotations_about(np.array([0.0, 0.0, 1.0]), opt.approach_steps):
                    yield np.array([0.0, 0.0, off]), axis, width


def _mesh_arrays(g) -> tuple[np.ndarray, np.ndarray]:
    V = np.array(g.vertices(), dtype=float)
    F = np.array([[g.tri_indices(i)[k] for k in range(3)] for i in range(g.num_tris)])
    return V, F


def _ray_hits(origin: np.ndarray, d: np.ndarray, V: np.ndarray, F: np.ndarray):
    """Distances along ray (origin, unit d) to every triangle (inf where missed),
    Moller-Trumbore, vectorised over triangles."""
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    e1, e2 = b - a, c - a
    p = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-12
    inv_det = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - a
    u = np.einsum("ij,ij->i", s, p) * inv_det
    qv = np.cross(s, e1)
    v = (qv @ d) * inv_det
    t = np.einsum("ij,ij->i", e2, qv) * inv_det
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-6)
    return np.where(hit, t, np.inf)


def _mesh_antipodal_candidates(solid: Solid, jaw_max: float, opt: GraspOptions):
    """(centre, jaw axis, width) on a triangle mesh: surface samples (area-weighted,
    fixed seed) paired with the point where the inward ray leaves the mesh, kept
    when both normals are antiparallel within the friction cone. Outward normals
    are taken as pointing away from the mesh centroid (fine for convex or
    star-shaped tools)."""
    V, F = _mesh_arrays(solid.geometry)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    area = np.linalg.norm(n, axis=1)
    keep = area > 1e-12
    n[keep] /= area[keep, None]
    centroid = V.mean(axis=0)
    centres = V[F].mean(axis=1)
    flip = np.einsum("ij,ij->i", n, centres - centroid) < 0
    n[flip] *= -1
    rng = np.random.default_rng(0)
    picks = rng.choice(len(F), size=opt.mesh_samples, p=area / area.sum())
    cos_cone = math.cos(opt.friction_cone)
    seen: set[tuple] = set()
    for t in picks:
        r1, r2 = rng.random(2)
        if r1 + r2 > 1:
            r1, r2 = 1 - r1, 1 - r2
        a, b, c = V[F[t]]
        p = a + r1 * (b - a) + r2 * (c - a)
        d = -n[t]
        hits = _ray_hits(p, d, V, F)
        hits[t] = np.inf
        k = int(np.argmin(hits))
        width = float(hits[k])
        if not np.isfinite(width) or width + opt.jaw_clearance > jaw_max or width < 2e-3:
            continue
        if float(n[k] @ n[t]) > -cos_cone:
            continue
        centre = p + 0.5 * width * d
        key = (*np.round(centre / 0.01).astype(int), *np.round(d, 1))
        if key in seen:
            continue
        seen.add(key)
        yield centre, d, width


def _face_candidates(solid: Solid, opt: GraspOptions):
    """(contact point, outward normal) pairs on flat faces, in the shape frame."""
    g = solid.geometry
    if isinstance(g, coal.Box):
        half = np.asarray(g.halfSide)
        for a in range(3):
            others = [i for i in range(3) if i != a]
            long_axis = max(others, key=lambda i: half[i])
            for sign in (1.0, -1.0):
                for off in _grid(-half[long_axis] + opt.edge_margin,
                                 half[long_axis] - opt.edge_margin, opt.positions):
                    p = np.zeros(3)
                    p[a] = sign * half[a]
                    p[long_axis] = off
                    n = np.zeros(3)
                    n[a] = sign
                    yield p, n
    elif isinstance(g, coal.Cylinder):
        for sign in (1.0, -1.0):
            yield np.array([0.0, 0.0, sign * g.halfLength]), np.array([0.0, 0.0, sign])


def hand_solids(world: World, arm: str) -> list[tuple[coal.CollisionGeometry, Mat4]]:
    """Collision shapes of an arm's hand, as poses in its TCP frame."""
    kin, cw = world.kin, world.collision
    a = kin.arms[arm]
    model = kin.model
    tcp = model.frames[kin.frame_id(a.tcp_frame)]
    T_joint_tcp = tcp.placement.homogeneous
    out = []
    for go in cw.geom_model.geometryObjects:
        if model.frames[go.parentFrame].name == a.hand_link:
            out.append((go.geometry, inv(T_joint_tcp) @ go.placement.homogeneous))
    return out


def hand_points(world: World, arm: str) -> np.ndarray:
    """(N, 3) points in the TCP frame whose convex hull holds the arm's hand shapes."""
    pts = []
    for geom, T in hand_solids(world, arm):
        if isinstance(geom, coal.Box):
            h = np.asarray(geom.halfSide)
            local = np.array([(x, y, z) for x in (-h[0], h[0]) for y in (-h[1], h[1])
                              for z in (-h[2], h[2])])
        elif isinstance(geom, (coal.Cylinder, coal.Capsule)):
            r, hl = geom.radius, geom.halfLength
            if isinstance(geom, coal.Capsule):
                hl += r
            a = np.linspace(0.0, 2 * math.pi, 16, endpoint=False)
            ring = np.c_[r * np.cos(a), r * np.sin(a)]
            local = np.vstack([np.c_[ring, np.full(16, z)] for z in (-hl, hl)])
        else:
            continue
        pts.append((T[:3, :3] @ local.T).T + T[:3, 3])
    return np.vstack(pts)


def hands_collide(hand_a: list[tuple[coal.CollisionGeometry, Mat4]], T_tool_a: Mat4,
                  hand_b: list[tuple[coal.CollisionGeometry, Mat4]], T_tool_b: Mat4) -> bool:
    """Whether two hands (:func:`hand_solids`) with their TCPs at ``T_tool_a`` and
    ``T_tool_b`` (both in the tool frame) overlap."""
    req, res = coal.CollisionRequest(), coal.CollisionResult()
    placed_b = [(g, T_tool_b @ T) for g, T in hand_b]
    for ga, T in hand_a:
        Ta = T_tool_a @ T
        ta = coal.Transform3s(Ta[:3, :3], Ta[:3, 3])
        for gb, Tb in placed_b:
            res.clear()
            if coal.collide(ga, ta, gb, coal.Transform3s(Tb[:3, :3], Tb[:3, 3]), req, res):
                return True
    return False


def _collides(hand: list[tuple[coal.CollisionGeometry, Mat4]], tool: Tool, T_tool_tcp: Mat4,
              ignore_within: float = 0.0) -> bool:
    req, res = coal.CollisionRequest(), coal.CollisionResult()
    for geom, T_tcp_g in hand:
        T = T_tool_tcp @ T_tcp_g
        tf = coal.Transform3s(T[:3, :3], T[:3, 3])
        for s in tool.solids:
            res.clear()
            ts = coal.Transform3s(s.T_parent_shape[:3, :3], s.T_parent_shape[:3, 3])
            if coal.collide(geom, tf, s.geometry, ts, req, res):
                if ignore_within <= 0.0:
                    return True
                c = res.getContact(0)
                if c.penetration_depth > ignore_within:
                    return True
    return False


def sample_grasps(world: World, arm: str, options: GraspOptions | None = None) -> list[Grasp]:
    """All collision-free grasps of the tool for ``arm``'s end effector.

    The list order is deterministic (shape, contact, axis, approach).
    """
    opt = options or GraspOptions()
    tool = world.tool
    a = world.kin.arms[arm]
    params = world.models[a.robot].ee_params
    hand = hand_solids(world, arm)
    grasps: list[Grasp] = []
    for solid in tool.solids:
        if not solid.graspable:
            continue
        T_s = solid.T_parent_shape
        if a.end_effector == "gripper":
            for c, axis, width in _antipodal_candidates(solid, params["jaw_max"], opt):
                for approach in _rotations_about(axis, opt.approach_steps):
                    T = T_s @ _frame(c, axis, approach)
                    if not _collides(hand, tool, T):
                        grasps.append(Grasp(len(grasps), T, float(width), solid.name))
        else:
            for p, n in _face_candidates(solid, opt):
                z = -n
                for y in _rotations_about(z, opt.approach_steps):
                    T = T_s @ _frame(p + 1e-3 * n, y, z)
                    # the cup touches the face: only deeper penetration is a collision
                    if not _collides(hand, tool, T, ignore_within=2e-3):
                        grasps.append(Grasp(len(grasps), T, 0.0, solid.name))
    return grasps
