"""Grasps cached on disk per tool and hand, keyed by a content hash (JSON, never pickle).

The key covers everything the grasps depend on: the tool's shapes, the hand's
collision geometry (from the URDF) and the sampling options. The cache folder
is ``$TAMP_TETHER_CACHE`` or ``~/.cache/tamp-tether``; an unreadable or stale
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


def cache_dir() -> Path:
    return Path(os.environ.get("TAMP_TETHER_CACHE", Path.home() / ".cache" / "tamp-tether"))


def grasp_key(world: World, arm: str, options: GraspOptions) -> str:
    h = hashlib.sha256()
    h.update(FORMAT.encode())
    h.update(json.dumps([asdict(s) for s in world.scenario.tool.shapes], sort_keys=True,
                        default=str).encode())
    for geom, T in hand_solids(world, arm):
        h.update(type(geom).__name__.encode())
        h.update(np.round(T, 9).tobytes())
        for attr in ("halfSide", "radius", "halfLength"):
            if hasattr(geom, attr):
                h.update(np.round(np.atleast_1d(getattr(geom, attr)), 9).tobytes())
    h.update(json.dumps(asdict(options), sort_keys=True).encode())
    return h.hexdigest()[:24]


def cached_grasps(world: World, arm: str, options: GraspOptions | None = None) -> list[Grasp]:
    """sample_grasps, memoised on disk."""
    opt = options or GraspOptions()
    path = cache_dir() / "grasps" / f"{grasp_key(world, arm, opt)}.json"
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
            json.dump(payload, f)
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only home is fine: the grasps are recomputed next time
    return grasps
