"""Read a scenario YAML file (and the files it extends) into a :class:`Scenario`.

Errors name the file the bad value came from, its dotted key path and what was
expected. Relative file paths (robot URDFs, meshes, ``extends``) are resolved
against the file that wrote them, and must stay inside the folders of
:mod:`tamp_tether.scenario.paths`. Every file is read within the bounds of
:mod:`tamp_tether.scenario.safeyaml` (size, aliases, nesting, duplicate keys).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import types
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from tamp_tether.errors import ScenarioError
from tamp_tether.scenario.convert import _short, convert_dataclass
from tamp_tether.scenario.paths import MODEL_NAME, allowed_roots, check_inside, find_scenario
from tamp_tether.scenario.safeyaml import read_yaml
from tamp_tether.scenario.schema import Scenario

MAX_EXTENDS_DEPTH = 8


def _read_yaml(path: Path, key: str, referrer: str) -> dict[str, Any]:
    try:
        exists = path.is_file()
    except (OSError, ValueError):
        exists = False
    if not exists:
        where = referrer or str(path)
        raise ScenarioError(where, key, "an existing file", f"not found: {path}")
    raw = read_yaml(path)
    if not isinstance(raw, dict):
        raise ScenarioError(str(path), "", "a YAML mapping at the top level",
                            type(raw).__name__)
    return raw


def _looks_like_path(model: str) -> bool:
    return "/" in model or model.endswith(".urdf")


def _resolve_paths(raw: dict[str, Any], base: Path, roots: list[Path], file: str) -> None:
    """Make the file paths that ``raw`` (one file's content) writes absolute; each must
    lie inside ``roots`` (:func:`~tamp_tether.scenario.paths.allowed_roots`)."""
    robots = raw.get("robots")
    if isinstance(robots, dict):
        for role, r in robots.items():
            if not (isinstance(r, dict) and isinstance(r.get("model"), str)):
                continue
            key = f"robots.{role}.model"
            if _looks_like_path(r["model"]):
                r["model"] = str(check_inside(base / r["model"], roots, file, key))
            elif not MODEL_NAME.match(r["model"]):
                raise ScenarioError(file, key, "a robot model name (a folder name such as "
                                    "nextage) or a path to a model folder or URDF",
                                    repr(r["model"][:60]))
    shape_lists = []
    for top, sub in (("tool", "shapes"), ("workcell", "obstacles")):
        if isinstance(raw.get(top), dict):
            shape_lists.append((f"{top}.{sub}", raw[top].get(sub)))
    for where, shapes in shape_lists:
        if isinstance(shapes, list):
            for i, s in enumerate(shapes):
                if isinstance(s, dict) and isinstance(s.get("file"), str):
                    s["file"] = str(check_inside(base / s["file"], roots, file,
                                                 f"{where}[{i}].file"))


def _merge(base: dict[str, Any], over: dict[str, Any], origins: dict[str, str], file: str,
           prefix: str = "") -> dict[str, Any]:
    """Deep-merge mappings (``over`` wins; lists are replaced, and so is a mapping
    whose ``type`` differs from the base's: a gadget of another type keeps none of
    the other's parameters); record key origins."""
    out = dict(base)
    for k, v in over.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict) and isinstance(out.get(k), dict) and (
                "type" not in v or v["type"] == out[k].get("type")):
            out[k] = _merge(out[k], v, origins, file, key)
        else:
            out[k] = v
            for stale in [o for o in origins if o == key or o.startswith(key + ".")]:
                del origins[stale]
            origins[key] = file
    return out


def merged_mapping(path: str | Path) -> dict[str, Any]:
    """The scenario file's content with its ``extends`` chain merged and its file paths
    resolved (absolute), before any type conversion: what a tool that writes scenarios
    (``bench --random``) starts from.

    Raises:
        ScenarioError: as :func:`load_scenario` for the files themselves.
    """
    p = Path(path)
    return _load_raw(p, {}, [], allowed_roots(p))


def _load_raw(path: Path, origins: dict[str, str], chain: list[Path], roots: list[Path],
              key: str = "", referrer: str = "", content: dict[str, Any] | None = None
              ) -> dict[str, Any]:
    """``content``: the top file's mapping, given in code (``path`` then only names it
    and its folder resolves relative paths)."""
    path = path.resolve()
    if path in chain:
        names = " -> ".join(p.name for p in [*chain, path])
        raise ScenarioError(str(chain[-1]), "extends", "no cycle of extends", names)
    if len(chain) >= MAX_EXTENDS_DEPTH:
        raise ScenarioError(str(path), "extends", f"at most {MAX_EXTENDS_DEPTH} levels")
    raw = _read_yaml(path, key, referrer) if content is None else content
    _resolve_paths(raw, path.parent, roots, str(path))
    merged: dict[str, Any] = {}
    ext = raw.get("extends")
    if ext is not None:
        if not isinstance(ext, str) or not ext:
            raise ScenarioError(str(path), "extends", "a relative path to a YAML file",
                                _short(ext))
        base = check_inside(path.parent / ext, roots, str(path), "extends")
        merged = _load_raw(base, origins, [*chain, path], roots, "extends", str(path))
        merged.pop("extends", None)
    origins.setdefault("", str(path))
    return _merge(merged, raw, origins, str(path))


def _origin_fn(origins: dict[str, str], top: str):
    def origin(key: str) -> str:
        """The file that wrote ``key`` or its nearest written ancestor."""
        k = key
        while k:
            if k in origins:
                return origins[k]
            if k.endswith("]") and "[" in k:  # (a key may itself end in "]")
                k = k[: k.rindex("[")]
            else:
                k = k.rsplit(".", 1)[0] if "." in k else ""
        return top

    return origin


def _check_cross_fields(sc: Scenario, origin) -> None:
    """Checks that span several keys."""
    if any(c in sc.name for c in "/\\\0") or sc.name in (".", ".."):
        raise ScenarioError(origin("name"), "name", "a name without '/', '\\' or NUL (it "
                            "names the default plan file)", repr(sc.name[:60]))
    names = list(sc.task.poses)
    if sc.task.start not in sc.task.poses:
        raise ScenarioError(origin("task.start"), "task.start",
                            f"the name of a pose in task.poses (one of: {', '.join(names)})",
                            repr(sc.task.start))
    if not sc.task.goals:
        raise ScenarioError(origin("task.goals"), "task.goals", "at least one goal", "[]")
    for i, g in enumerate(sc.task.goals):
        if g not in sc.task.poses:
            raise ScenarioError(origin("task.goals"), f"task.goals[{i}]",
                                f"the name of a pose in task.poses (one of: {', '.join(names)})",
                                repr(g))
    if (sc.tool.cable_attach is None) == (sc.cable.hand is None):
        key = "tool.cable_attach" if sc.cable.hand is None else "cable.hand"
        raise ScenarioError(origin(key), key,
                            "exactly one cable end: tool.cable_attach (the cable leaves the "
                            "tool) or cable.hand (it leaves a master end effector; then "
                            "tool.cable_attach: null)",
                            "neither" if sc.cable.hand is None else "both")
    if sc.cable.omega_range is not None:
        lo, hi = sc.cable.omega_range
        a, b = sc.cable.omega - sc.cable.omega_tolerance, sc.cable.omega + sc.cable.omega_tolerance
        if not lo <= hi:
            raise ScenarioError(origin("cable.omega_range"), "cable.omega_range",
                                "[smallest, largest] tool -> slider distance, smallest <= "
                                "largest", f"[{lo:g}, {hi:g}] (an empty range)")
        if lo < a - 1e-9 or hi > b + 1e-9:
            raise ScenarioError(origin("cable.omega_range"), "cable.omega_range",
                                f"a range within cable.omega -+ cable.omega_tolerance "
                                f"([{a:g}, {b:g}] m)", f"[{lo:g}, {hi:g}]")
    shape_sets = [("tool.shapes", sc.tool.shapes), ("workcell.obstacles", sc.workcell.obstacles)]
    if not sc.tool.shapes:
        raise ScenarioError(origin("tool.shapes"), "tool.shapes", "at least one shape", "[]")
    needs = {"box": ("size",), "cylinder": ("radius", "length"), "capsule": ("radius", "length"),
             "sphere": ("radius",), "mesh": ("file",)}
    for base, shapes in shape_sets:
        for i, s in enumerate(shapes):
            key = f"{base}[{i}]"
            for field_name in needs[s.shape]:
                if getattr(s, field_name) is None:
                    raise ScenarioError(origin(key), f"{key}.{field_name}",
                                        f"a value for a {s.shape}", "nothing")
            for other in ("size", "radius", "length", "file"):
                if other not in needs[s.shape] and getattr(s, other) is not None:
                    raise ScenarioError(origin(key), f"{key}.{other}",
                                        f"no '{other}' for a {s.shape} "
                                        f"(it takes {', '.join(needs[s.shape])})", "a value")
            if s.file is not None and not Path(s.file).is_file():
                raise ScenarioError(origin(key), f"{key}.file", "an existing mesh file",
                                    s.file)


def _huge_int_key(obj: Any, key: str = "") -> str | None:
    """The key path of the first integer Python cannot print (over 4300 digits)."""
    if isinstance(obj, int) and not isinstance(obj, bool):
        try:
            repr(obj)
        except ValueError:
            return key
        return None
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(
        obj, list) else ()
    for k, v in items:
        sub = f"{key}[{k}]" if isinstance(obj, list) else f"{key}.{k}" if key else str(k)
        found = _huge_int_key(v, sub)
        if found is not None:
            return found
    return None


#: The name a scenario given as a mapping goes by in messages and plan files.
MAPPING_NAME = "<mapping>"


def load_scenario(path: str | Path | Mapping[str, Any], base_dir: str | Path | None = None
                  ) -> Scenario:
    """Load, merge (``extends``) and validate a scenario file, or a scenario written
    in code as a mapping of the file's content.

    Args:
        path: The scenario file, or the relative name of a shipped one
            (``balancer/task_i.yaml``; see :func:`~tamp_tether.scenario.paths.find_scenario`),
            or a mapping (as the YAML file would read: ``extends``, ``task``, ...).
        base_dir: For a mapping: the folder its relative paths (``extends``, robot
            models, meshes) are relative to (None: the current folder). Messages name
            the scenario ``<base_dir>/<mapping>``.

    Raises:
        ScenarioError: naming the file, the key path and what was expected.
    """
    content = None
    if isinstance(path, Mapping):
        content = copy.deepcopy(dict(path))
        path = Path(base_dir if base_dir is not None else Path.cwd()).resolve() / MAPPING_NAME
    else:
        path = find_scenario(path)
    origins: dict[str, str] = {}
    raw = _load_raw(path, origins, [], allowed_roots(path), content=content)
    top = str(path)
    origin = _origin_fn(origins, top)
    raw.pop("extends", None)
    gadget = raw.get("gadget")
    params: dict[str, Any] = {}
    if isinstance(gadget, dict):
        params = {k: v for k, v in gadget.items() if k != "type"}
        raw["gadget"] = {k: v for k, v in gadget.items() if k == "type"}
    if "schema_version" not in raw:
        raise ScenarioError(top, "schema_version", "schema_version: 1", "nothing")
    sc = convert_dataclass(Scenario, raw, "", origin, source=str(path))
    merged = {**raw, "gadget": {**raw["gadget"], **params}}  # a mapping: converted above
    try:
        canonical = json.dumps(merged, sort_keys=True, default=str)
    except ValueError:  # an integer too long to print, in the untyped gadget parameters
        key = _huge_int_key(merged) or ""
        raise ScenarioError(origin(key), key, "a number of at most 4300 digits",
                            "a longer integer") from None
    sc = dataclasses.replace(sc, content_hash=hashlib.sha256(canonical.encode()).hexdigest())
    if params:
        sc = dataclasses.replace(
            sc, gadget=dataclasses.replace(sc.gadget, params=types.MappingProxyType(params)))
    _check_cross_fields(sc, origin)
    return sc

