"""Scenario shapes as coal geometry, plus the points that bound them (for convex hulls)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import coal
import numpy as np
from numpy.typing import NDArray

from tamp_tether.geometry import Mat4
from tamp_tether.scenario.schema import Shape


@dataclass(frozen=True)
class Solid:
    """A coal geometry at a fixed pose in its parent frame.

    Attributes:
        name: Report name.
        geometry: The coal collision geometry (centred on its own frame).
        T_parent_shape: Pose of the geometry in its parent frame.
        hull_points: Points in the parent frame whose convex hull is the shape (or
            a close inscribed polygonal approximation for round shapes) [m].
    """

    name: str
    geometry: coal.CollisionGeometry
    T_parent_shape: Mat4
    hull_points: NDArray[np.float64]
    graspable: bool = True


def _circle_points(radius: float, z_values: list[float], n: int = 24) -> np.ndarray:
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return np.array([(radius * math.cos(t), radius * math.sin(t), z) for z in z_values
                     for t in a])


def solid_from_shape(shape: Shape, default_name: str) -> Solid:
    """Build the coal geometry and hull points of one scenario shape."""
    T = shape.pose.matrix()
    name = shape.name or default_name
    if shape.shape == "box":
        sx, sy, sz = shape.size  # type: ignore[misc]
        geom: coal.CollisionGeometry = coal.Box(sx, sy, sz)
        local = np.array([(x, y, z) for x in (-sx / 2, sx / 2) for y in (-sy / 2, sy / 2)
                          for z in (-sz / 2, sz / 2)])
    elif shape.shape == "cylinder":
        r, h = shape.radius, shape.length
        geom = coal.Cylinder(r, h)
        local = _circle_points(r, [-h / 2, h / 2])
    elif shape.shape == "capsule":
        r, h = shape.radius, shape.length
        geom = coal.Capsule(r, h)
        local = np.vstack([_circle_points(r, [-h / 2, h / 2]),
                           [(0, 0, -h / 2 - r), (0, 0, h / 2 + r)]])
    elif shape.shape == "sphere":
        r = shape.radius
        geom = coal.Sphere(r)
        local = np.vstack([_circle_points(r, [0.0]), [(0, 0, -r), (0, 0, r)]])
    else:  # mesh
        loader = coal.MeshLoader()
        geom = loader.load(shape.file, np.full(3, shape.scale))
        local = np.array(geom.vertices()) if hasattr(geom, "vertices") else np.zeros((0, 3))
    pts = (T[:3, :3] @ np.asarray(local, float).T).T + T[:3, 3]
    return Solid(name, geom, T, pts, shape.graspable)
