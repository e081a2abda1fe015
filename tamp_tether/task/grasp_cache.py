"""Grasps cached on disk per tool and hand, keyed by a content hash (JSON, never pickle).

The key covers everything the grasps depend on: the tool's shapes as built (a
mesh's vertices and triangles, not only its file name), the hand's collision
geometry (from the URDF), the end effector and its numbers (the jaw's opening)
and the sampling options. The cache folder
is ``$TAMP_TETHER_CACHE`` or ``~/.cache/tamp-tether`` (``off``: none); an unreadable or stale
entry is recomputed, and entries are written to a temporary file and renamed.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import asdict
from pathlib import Path

import numpy as np

from tamp_tether.task.grasps import Grasp, GraspOptions, hand_solids, sample_grasps
from tamp_tether.world.world import World

FORMAT = "tamp-tether-grasps/1"
#: Part of every key: raise it when the sampler changes what it returns.
SAMPLER_VERSION = 2


def cache_dir() -> Path | None:
    """The disk caches' folder: ``$TAMP_TETHER_CACHE``, else ``~/.cache/tamp-tether``;
    None (no disk cache) when that variable is ``off``."""
    value = os.environ.get("TAMP_TETHER_CACHE")
    if value == "off":
        return None
    return Path(value) if value else Path.home() / ".cache" / "tamp-tether"


def feed_geometry(h, geom) -> None:
    """Feed a coal geometry's content to the hash ``h``: its type, its dimensions and,
    for a mesh, its vertices and triangles."""
    h.update(type(geom).__name__.encode())
    for attr in ("halfSide", "radius", "halfLength"):
        if hasattr(geom, attr):
            h.update(np.round(np.atleast_1d(getattr(geom, attr)), 9).tobytes())
    n_v = getattr(geom, "num_vertices", 0)
    if n_v:
        h.update(np.round(np.asarray(geom.vertices(), float), 9).tobytes())
        tris = [geom.tri_indices(i) for i in range(geom.num_tris)]
        h.update(np.array([[t[0], t[1], t[2]] for t in tris], np.int64).tobytes())


def grasp_key(world: World, arm: str, options: GraspOptions) -> str:
    h = hashlib.sha256()
    h.update(f"{FORMAT}|{SAMPLER_VERSION}".encode())
    h.update(json.dumps([asdict(s) for s in world.scenario.tool.shapes], sort_keys=True,
                        default=str).encode())
    for solid in world.tool.solids:
        h.update(f"{solid.name}|{solid.graspable}".encode())
        h.update(np.round(solid.T_parent_shape, 9).tobytes())
        feed_geometry(h, solid.geometry)
    a = world.kin.arms[arm]
    model = world.models[a.robot]
    h.update(json.dumps([a.end_effector, sorted(model.ee_params.items())]).encode())
    for geom, T in hand_solids(world, arm):
        h.update(np.round(T, 9).tobytes())
        feed_geometry(h, geom)
    h.update(json.dumps(asdict(options), sort_keys=True).encode())
    return h.hexdigest()[:24]


def cached_grasps(world: World, arm: str, options: GraspOptions | None = None) -> list[Grasp]:
    """sample_grasps, memoised on disk."""
    opt = options or GraspOptions()
    folder = cache_dir()
    if folder is None:
        return sample_grasps(world, arm, opt)
    path = folder / "grasps" / f"{grasp_key(world, arm, opt)}.json"
    try:
        data = json.loads(path.read_text())
        if data.get("format") == FORMAT:
            return [Grasp(i, np.array(g["T_tool_tcp"]), g["width"], g["shape"])
                    for i, g in enumerate(data["grasps"])]
    except (OSError, ValueError, KeyError, TypeError):
        pass
    grasps = sample_grasps(world, arm, opt)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        payload = {"format": FORMAT, "tool": world.tool.name, "arm": arm,
                   "grasps": [{"T_tool_tcp": g.T_tool_tcp.tolist(), "width": g.width,
                               "shape": g.shape} for g in grasps]}
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(payload))
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only home is fine: the grasps are recomputed next time
    return grasps
