"""Scenario shapes as coal geometry, plus the points that bound them (for convex hulls)."""

from __future__ import annotations

import contextlib
import logging
import math
import os
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass

import coal
import numpy as np
from numpy.typing import NDArray

from tamp_tether.errors import ScenarioError
from tamp_tether.geometry import Mat4
from tamp_tether.scenario.schema import Shape

log = logging.getLogger(__name__)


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


@contextlib.contextmanager
def _native_stderr_to_log() -> Iterator[None]:
    """Send what native code writes to the process's stderr (coal's Eigen complains
    there about a broken mesh) to this module's log instead: the CLI's one line of
    error stays one line."""
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no stderr at all: nothing to keep clean
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            said = tmp.read().decode("utf-8", "replace").strip()
            if said:
                log.debug("coal: %s", said)


#: Largest mesh file read [bytes].
MAX_MESH_BYTES = 20_000_000


def _load_mesh(shape: Shape) -> tuple[coal.CollisionGeometry, np.ndarray]:
    """A scenario mesh and its vertices [m]; a file coal cannot read, or one without a
    triangle or with a non-finite vertex, is bad input naming the file."""
    file = str(shape.file)
    what = "a mesh file (STL, OBJ, DAE) with at least one triangle"
    try:
        size = os.stat(file).st_size
    except OSError as exc:
        raise ScenarioError(file, "", what, exc.strerror or str(exc)) from None
    if size > MAX_MESH_BYTES:
        raise ScenarioError(file, "", f"a mesh file of at most {MAX_MESH_BYTES / 1e6:g} MB",
                            f"{size} bytes")
    try:
        with _native_stderr_to_log():
            geom = coal.MeshLoader().load(file, np.full(3, shape.scale))
    except Exception as exc:  # coal's (assimp's) message: the lines after "message:"
        lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
        start = next((i for i, ln in enumerate(lines) if ln.startswith("message:")), -1)
        why = [ln for ln in lines[start + 1:] if not ln.startswith("Hint:")] or lines[-1:]
        raise ScenarioError(file, "", what, "; ".join(why)[:300] or type(exc).__name__
                            ) from None
    verts = np.asarray(geom.vertices(), float) if hasattr(geom, "vertices") else np.zeros((0, 3))
    if getattr(geom, "num_tris", 1) == 0 or verts.size == 0:
        raise ScenarioError(file, "", what, "no triangle")
    if not np.isfinite(verts).all():
        raise ScenarioError(file, "", what, "a vertex that is not a finite number")
    return geom, verts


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
        geom, local = _load_mesh(shape)
    pts = (T[:3, :3] @ np.asarray(local, float).T).T + T[:3, 3]
    return Solid(name, geom, T, pts, shape.graspable)
