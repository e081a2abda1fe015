"""The regrasp graph's node verdicts cached on disk (JSON, never pickle).

A node's verdict (its IK solutions at the grasp, pre-grasp and lift, or why it has
none) is a pure function of the world and the graph's settings: every node draws
its IK restarts from its own generator, seeded from the solve's seed and the node
(:meth:`RegraspGraph._evaluate`). The verdicts of one world and settings are kept in
one file, named by a content hash of everything they depend on
(:func:`world_digest`: the combined URDF, the collision geometry as built with its
placements, the links never checked (SRDF), the margins, the home pose, the
scenario but its task, the versions of the packages that compute them; and the
graph's options, node test settings, arms and seed). Within a file an entry is
keyed by the node and its content (the tool pose, the grasp). An entry holds the
moving arm's joints only; one whose other joints are not the home pose's, bit for
bit, is not kept. A warm solve therefore makes the same plan as a cold one, byte
for byte, and counts the same node evaluations toward the graph's work budget.

The folder is ``$TAMP_TETHER_CACHE`` (or ``~/.cache/tamp-tether``) ``/nodes``
(``TAMP_TETHER_CACHE=off``: no file, and ``TMSOptions.node_cache`` turns it off); an
unreadable or foreign file is ignored; new entries are merged into the file as it
is on disk then, written to a temporary file and renamed (two solves writing at
once lose entries, never a file).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Mapping
from dataclasses import fields, is_dataclass
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from tamp_tether import __version__
from tamp_tether.task.grasp_cache import cache_dir, feed_geometry

if TYPE_CHECKING:
    from tamp_tether.world.world import World

FORMAT = "tamp-tether-nodes/1"
#: Part of every key: raise it when a node's evaluation changes what it returns.
EVALUATION_VERSION = 1
#: The packages whose numbers a verdict depends on.
PACKAGES = ("pin", "coal", "placo", "numpy")


def _package_versions() -> str:
    out = []
    for name in PACKAGES:
        try:
            out.append(f"{name}={metadata.version(name)}")
        except metadata.PackageNotFoundError:
            out.append(f"{name}=?")
    return ",".join(out)


def world_digest(world: World) -> str:
    """A content hash of what a node verdict depends on in ``world``."""
    h = hashlib.sha256()
    h.update(f"{FORMAT}|{EVALUATION_VERSION}|{__version__}|{_package_versions()}".encode())
    h.update(world.kin.urdf.encode())
    h.update(np.ascontiguousarray(world.kin.home, dtype=float).tobytes())
    for go in world.collision.geom_model.geometryObjects:
        h.update(f"{go.name}|{int(go.parentJoint)}|{int(go.parentFrame)}".encode())
        h.update(np.round(go.placement.homogeneous, 12).tobytes())
        feed_geometry(h, go.geometry)
    h.update(json.dumps(sorted(world.collision.margins.items())).encode())
    for name in sorted(world.models):
        m = world.models[name]
        srdf = m.srdf_path.read_bytes() if m.srdf_path is not None else b""
        h.update(f"{name}|{m.end_effector}|{sorted(m.ee_params.items())}".encode())
        h.update(hashlib.sha256(srdf).digest())
    sc = _plain(world.scenario)
    for key in ("task", "source", "content_hash", "name", "description", "extends"):
        sc.pop(key, None)
    for key in ("seed", "time_limit", "method"):
        sc["planner"].pop(key, None)
    h.update(json.dumps(sc, sort_keys=True, default=str).encode())
    return h.hexdigest()


def _plain(obj):
    """A dataclass tree as plain dicts and lists (its mappings may be read-only views)."""
    if is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _plain(getattr(obj, f.name)) for f in fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


def entry_key(node_repr: str, T_world_tool: NDArray[np.float64], kind: str,
              T_tool_tcp: NDArray[np.float64]) -> str:
    """The key of one node's entry: the node (its name enters its IK restarts' seed)
    and its content."""
    h = hashlib.blake2b(digest_size=12)
    h.update(f"{node_repr}|{kind}".encode())
    h.update(np.ascontiguousarray(T_world_tool, dtype=float).tobytes())
    h.update(np.ascontiguousarray(T_tool_tcp, dtype=float).tobytes())
    return h.hexdigest()


class NodeCache:
    """The verdicts of one world and graph setting: ``get`` / ``put`` by entry key,
    ``save`` writes the new ones. Verdicts are a failure (str) or the moving arm's
    joints at the grasp, pre-grasp and lift (None off the table)."""

    def __init__(self, path: Path | None) -> None:
        self.path = path
        self._entries: dict[str, object] = {}
        self._new: dict[str, object] = {}
        self.hits = 0
        if path is not None:
            self._entries = _read(path)

    @classmethod
    def open(cls, world: World, setting: str) -> NodeCache:
        """The cache file of ``world`` and the graph's ``setting`` (its options, node
        test, arms and seed, as text)."""
        folder = cache_dir()
        if folder is None:
            return cls(None)
        h = hashlib.sha256(f"{world_digest(world)}|{setting}".encode())
        return cls(folder / "nodes" / f"{h.hexdigest()[:24]}.json")

    def get(self, key: str) -> object | None:
        v = self._entries.get(key)
        if v is not None:
            self.hits += 1
        return v

    def put(self, key: str, verdict: object) -> None:
        self._entries[key] = verdict
        self._new[key] = verdict

    def save(self) -> None:
        """Merge the new entries into the file on disk (a read-only folder is fine:
        they are computed again next time)."""
        if self.path is None or not self._new:
            return
        try:
            merged = _read(self.path)
            merged.update(self._new)
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=self.path.parent, suffix=".tmp")
            with os.fdopen(fd, "w") as f:
                f.write(json.dumps({"format": FORMAT, "entries": merged}))
            os.replace(tmp, self.path)
            self._new = {}
        except OSError:
            pass


def _read(path: Path) -> dict[str, object]:
    try:
        data = json.loads(path.read_text())
        if isinstance(data, dict) and data.get("format") == FORMAT \
                and isinstance(data.get("entries"), dict):
            return data["entries"]
    except (OSError, ValueError):
        pass
    return {}
