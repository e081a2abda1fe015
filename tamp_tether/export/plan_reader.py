"""Reading a plan file (``tamp-tether validate``, ``view``, and ``solve --html``).

A plan file is accepted when it is UTF-8 JSON text, its ``format`` is
``tamp-tether-plan/1``, it follows the JSON Schema (``plan_schema.PLAN_SCHEMA``,
checked with ``jsonschema``), every number in it is finite, and it is consistent
where a schema cannot say so (one value per joint, times that increase, grasps
that exist). Anything else raises :class:`~tamp_tether.errors.PlanFileError`
naming the file, the first bad key as a JSON path
(``trajectories.master.points[3].positions[2]``) and what was expected.

Speed: plan files are 5-30 MB, most of it a few long arrays of records (the
trajectory points, the samples, the assistant's steps, the waypoints). Checking
those value by value with ``jsonschema`` costs seconds, so ``jsonschema`` checks
the file with a copy of the schema that does not look inside them (BULK), and
:func:`~tamp_tether.export.plan_columns.check_column` checks their records
against the same subschemas one column at a time (Python's type of every value,
then sums and numpy for the numbers).
"""

from __future__ import annotations

import copy
import itertools
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import jsonschema
import numpy as np

from tamp_tether.errors import NoPlanInFile, PlanFileError
from tamp_tether.export.plan_columns import (
    assert_column_schema,
    check_column,
    describe,
    fits_float,
    json_path,
    show,
)
from tamp_tether.export.plan_schema import FORMAT, NO_PLAN_STATUSES, PLAN_SCHEMA
from tamp_tether.files import FileProblem, read_bounded

#: Larger files are refused before they are read [bytes] (real plans: 5-30 MB).
MAX_BYTES = 256 * 2**20
#: The long arrays of records checked column by column (``*``: every key or item).
BULK = (("trajectories", "*", "points"), ("samples",), ("assistant", "samples"),
        ("grasps",), ("actions", "*", "segments"))
#: Two robots' trajectories share their times up to this [s].
TIME_TOLERANCE = 1e-9
#: ``jsonschema`` errors looked at for the first in the file (a file that breaks
#: the schema in many places need not be listed in full).
MAX_SCHEMA_ERRORS = 500

_Path = tuple[str | int, ...]


class Fault(NamedTuple):
    """Where a plan breaks the format: JSON path, what was expected, what was found."""

    path: _Path
    expected: str
    got: str


class _DuplicateKey(Exception):
    def __init__(self, key: str) -> None:
        self.key = key


def _no_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object; a key given twice is an error (json's default keeps the last)."""
    out = dict(pairs)
    if len(out) != len(pairs):
        seen: set[str] = set()
        for k, _ in pairs:
            if k in seen:
                raise _DuplicateKey(k)
            seen.add(k)
    return out


def read_plan(path: str | Path) -> dict[str, Any]:
    """The plan in the file ``path``, checked (see the module's docstring).

    Raises:
        PlanFileError: not a readable, well-formed plan file.
    """
    p = Path(path)
    file = str(p)
    try:
        data = read_bounded(p, MAX_BYTES, "plan file")
    except FileProblem as exc:
        raise PlanFileError(file, "(file)", exc.expected, exc.got) from None
    return parse_plan(data, file)


def parse_plan(data: bytes | str, file: str = "plan") -> dict[str, Any]:
    """The plan in ``data`` (the bytes or the text of a plan file), checked.

    Raises:
        PlanFileError: not a well-formed plan; ``file`` names it in the message.
    """
    plan = _parse_json(data, file)
    if type(plan) is not dict:
        raise PlanFileError(file, "(top level)", "a JSON object (a tamp-tether plan)",
                            show(plan))
    if "format" not in plan:
        raise PlanFileError(file, "format", json.dumps(FORMAT), "no such key (not a plan file?)")
    if plan["format"] != FORMAT:
        raise PlanFileError(file, "format", json.dumps(FORMAT), show(plan["format"]))
    fault = first_fault(plan)
    if fault is not None:
        raise PlanFileError(file, json_path(fault.path), fault.expected, fault.got)
    return plan


def require_plan(plan: dict[str, Any], file: str = "plan") -> dict[str, Any]:
    """``plan`` if it holds a plan (any status but ``no_plan`` and ``timeout``).

    Raises:
        NoPlanInFile: the run that wrote it found no plan, or was stopped.
    """
    if plan["status"] in NO_PLAN_STATUSES:
        raise NoPlanInFile(file, plan["status"], plan["reason"])
    return plan


def first_fault(plan: dict[str, Any]) -> Fault | None:
    """The first place (in the file's order) where ``plan`` (a parsed JSON object)
    breaks the format, or None."""
    skeleton, bulk = _skeleton(plan)
    faults = [_fault(e) for e in itertools.islice(_VALIDATOR.iter_errors(plan),
                                                  MAX_SCHEMA_ERRORS)]
    f = _first_non_finite(skeleton)
    if f is not None:
        faults.append(f)
    for path, values, schema in bulk:
        c = check_column(schema, values)
        if c is not None:
            index, rel, expected, got = c
            faults.append(Fault((*path, index, *rel), expected, got))
    if faults:
        return min(faults, key=lambda f: _order(plan, f.path))
    if plan["status"] in NO_PLAN_STATUSES:
        return None
    return _consistency_fault(plan)






# --- JSON text ---------------------------------------------------------------------


def _parse_json(data: bytes | str, file: str) -> Any:
    if isinstance(data, bytes):
        if not data or data.isspace():
            raise PlanFileError(file, "(file)", "a JSON plan file", "an empty file")
        if data.startswith((b"\xff\xfe", b"\xfe\xff")):
            raise PlanFileError(file, "(file)", "a JSON plan file (UTF-8 text)",
                                "UTF-16 or UTF-32 text")
        if b"\x00" in data[:8192]:
            raise PlanFileError(file, "(file)", "a JSON plan file (UTF-8 text)",
                                "binary data (NUL bytes)")
        try:
            text = data.decode("utf-8-sig")  # a byte-order mark is harmless
        except UnicodeDecodeError as exc:
            raise PlanFileError(file, "(file)", "a JSON plan file (UTF-8 text)",
                                f"bytes that are not UTF-8 (0x{data[exc.start]:02x} at byte "
                                f"{exc.start})") from None
    else:
        text = data
    if not text or text.isspace():
        raise PlanFileError(file, "(file)", "a JSON plan file", "an empty file")
    try:
        # NaN and Infinity literals are read as floats here and refused by the
        # finiteness check, which names their key
        return json.loads(text, object_pairs_hook=_no_duplicate_keys)
    except _DuplicateKey as exc:
        raise PlanFileError(file, exc.key, "each key once in an object",
                            f"{exc.key!r} twice") from None
    except json.JSONDecodeError as exc:
        where = f"{exc.msg}{'' if exc.msg.endswith(' at') else ' at'} line {exc.lineno} " \
                f"column {exc.colno}"
        if _ends_early(text, exc):
            got = f"a text that ends early, a truncated file? ({where})"
        else:
            got = f"invalid JSON ({where})"
        raise PlanFileError(file, "(file)", "a JSON plan file", got) from None
    except RecursionError:
        raise PlanFileError(file, "(file)", "a JSON plan file",
                            "arrays or objects nested too deeply") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise PlanFileError(file, "(file)", "a JSON plan file",
                            f"invalid JSON ({str(exc).split(':')[0]})") from None


# --- the schema on the file without its long arrays --------------------------------




def _is_number(checker: Any, v: Any) -> bool:
    return (type(v) is float and math.isfinite(v)) or (type(v) is int and fits_float(v))


def _is_integer(checker: Any, v: Any) -> bool:
    return type(v) is int


# numbers are finite; an integer is written as one (3, not 3.0), as check_column has it
_Validator = jsonschema.validators.extend(
    jsonschema.Draft202012Validator,
    type_checker=jsonschema.Draft202012Validator.TYPE_CHECKER.redefine_many(
        {"number": _is_number, "integer": _is_integer}))


def _schema_at(path: Sequence[str | int], root: dict[str, Any] = PLAN_SCHEMA
               ) -> dict[str, Any] | None:
    """The subschema of ``root`` that applies at ``path`` (properties, items and
    additionalProperties only; ``*``: any key or item), or None."""
    s: Any = root
    for k in path:
        if not isinstance(s, dict):
            return None
        if isinstance(k, int) or (k == "*" and "items" in s):
            s = s.get("items")
        elif k in s.get("properties", {}):
            s = s["properties"][k]
        else:
            s = s.get("additionalProperties")
    return s if isinstance(s, dict) else None


def _bulk_items(pattern: tuple[str, ...]) -> dict[str, Any]:
    schema = _schema_at(pattern)
    if schema is None or "items" not in schema:
        raise TypeError(f"plan schema: no array of records at {'.'.join(pattern)}")
    return schema["items"]


def _shallow_schema() -> dict[str, Any]:
    """PLAN_SCHEMA that does not look inside the BULK arrays (their type and length
    it still checks)."""
    out = copy.deepcopy(PLAN_SCHEMA)
    for pattern in BULK:
        del _schema_at(pattern, out)["items"]  # type: ignore[index]
    return out


_VALIDATOR = _Validator(_shallow_schema())
#: The JSON tokens a file cut short can end inside of (NaN and Infinity: see
#: _parse_json).
_WORDS = ("true", "false", "null", "NaN", "Infinity", "-Infinity")
_NUMBER_CHARS = frozenset("0123456789+-.eE")


def _ends_early(text: str, exc: json.JSONDecodeError) -> bool:
    """The parser stopped at the end of the text, or inside its last token (a string,
    a number cut after its sign, point or exponent, or a word): the file was cut
    short, not written wrong."""
    tail = text[exc.pos:].rstrip()
    return (not tail or exc.msg.startswith("Unterminated string")
            or all(c in _NUMBER_CHARS for c in tail)
            or any(w.startswith(tail) and w != tail for w in _WORDS))


def _skeleton(plan: dict[str, Any]) -> tuple[dict[str, Any], list[tuple[_Path, list, dict]]]:
    """``plan`` without the records of its BULK arrays (copies along the way:
    ``plan`` is not changed), and those arrays with their item schemas."""
    bulk: list[tuple[_Path, list, dict]] = []

    def trim(node: Any, pattern: tuple[str, ...], path: _Path, item: dict) -> Any:
        if not pattern:
            if type(node) is list:
                bulk.append((path, node, item))
                return []
            return node
        key, rest = pattern[0], pattern[1:]
        if key == "*":
            if type(node) is dict:
                return {k: trim(v, rest, (*path, k), item) for k, v in node.items()}
            if type(node) is list:
                return [trim(v, rest, (*path, i), item) for i, v in enumerate(node)]
            return node
        if type(node) is dict and key in node:
            return {**node, key: trim(node[key], rest, (*path, key), item)}
        return node

    skeleton: Any = plan
    for pattern in BULK:
        skeleton = trim(skeleton, pattern, (), _bulk_items(pattern))
    return skeleton, bulk


def _fault(err: jsonschema.ValidationError) -> Fault:
    path: _Path = tuple(err.absolute_path)
    v, value, inst, schema = err.validator, err.validator_value, err.instance, err.schema
    if v == "required":
        key = next(k for k in value if k not in inst)
        sub = schema.get("properties", {}).get(key) or _schema_at((*path, key)) or {}
        return Fault((*path, key), describe(sub), "nothing (the key is missing)")
    if v == "additionalProperties":
        known = list(schema.get("properties", {}))
        key = next(k for k in inst if k not in known)
        names = ", ".join(known[:12]) + (", …" if len(known) > 12 else "")
        return Fault((*path, key), f"only the keys {names}", "an unknown key")
    if v in ("minItems", "maxItems"):
        n = "at least" if v == "minItems" else "at most"
        return Fault(path, schema.get("description") or f"an array of {n} {value} items",
                     show(inst))
    if v == "uniqueItems":
        seen = []
        for k, x in enumerate(inst):
            if x in seen:
                return Fault((*path, k), f"{describe(schema)} (this one repeats item "
                             f"{seen.index(x)})", show(x))
            seen.append(x)
    if v == "minProperties":
        return Fault(path, describe(schema), show(inst))
    return Fault(path, describe(schema), show(inst))




def _first_non_finite(node: Any) -> Fault | None:
    """The first number (in the file's order) that is NaN, infinite or too large."""
    stack: list[tuple[_Path, Any]] = [((), node)]
    while stack:
        path, x = stack.pop()
        t = type(x)
        if t is dict:
            stack.extend(((*path, k), v) for k, v in reversed(x.items()))
        elif t is list:
            stack.extend(((*path, i), v) for i, v in reversed(list(enumerate(x))))
        elif (t is float and not math.isfinite(x)) or (t is int and not fits_float(x)):
            return Fault(path, "a finite number", show(x))
    return None


def _order(doc: Any, path: _Path) -> tuple[int, ...]:
    """Where ``path`` is in the file: the position of each key or item on the way
    (a missing key comes after its object's keys)."""
    out = []
    node = doc
    for k in path:
        if type(node) is dict:
            keys = list(node)
            out.append(keys.index(k) if k in node else len(keys))
            node = node.get(k)  # type: ignore[arg-type]
        elif type(node) is list and isinstance(k, int):
            out.append(k)
            node = node[k] if k < len(node) else None
        else:
            out.append(0)
            node = None
    return tuple(out)


# --- long arrays of records, a column at a time -------------------------------------




















for _pattern in BULK:
    assert_column_schema(_bulk_items(_pattern), ".".join(_pattern))


# --- what a schema cannot say -------------------------------------------------------


def _consistency_fault(plan: dict[str, Any]) -> Fault | None:
    """The first place where a (schema-valid) plan contradicts itself, or None."""
    names = plan["joint_names"]
    known = set(names)
    if len(plan["q_start"]) != len(names):
        return Fault(("q_start",), f"{len(names)} numbers (one per joint_names)",
                     show(plan["q_start"]))
    grasps: set[int] = set()
    for k, g in enumerate(plan["grasps"]):
        if g["index"] in grasps:
            return Fault(("grasps", k, "index"), "an index no other grasp has", show(g["index"]))
        grasps.add(g["index"])
    for i, a in enumerate(plan["actions"]):
        if a["index"] != i:
            return Fault(("actions", i, "index"), f"{i} (its place in actions)", show(a["index"]))
        if "grasp" in a and a["grasp"] not in grasps:
            return Fault(("actions", i, "grasp"), "the index of one of grasps", show(a["grasp"]))
        if a["end_time"] < a["start_time"]:
            return Fault(("actions", i, "end_time"), f"a time ≥ its start_time "
                         f"({a['start_time']} s)", show(a["end_time"]))
        for j, s in enumerate(a["segments"]):
            at = ("actions", i, "segments", j)
            f = _joints_fault(s["joints"], known, (*at, "joints"))
            if f is None:
                f = _lengths_fault([s["waypoints"]], ("waypoints",), len(s["joints"]),
                                   "segment's joints", at)
            if f is not None:
                return f
    if not any(a["segments"] for a in plan["actions"]):
        return Fault(("actions",), "actions with segments (the robots' moves)",
                     "no segment at all")
    assistant = plan["assistant"]
    if assistant is not None:
        f = _joints_fault(assistant["joints"], known, ("assistant", "joints"))
        if f is None:
            f = _lengths_fault([[s["q"] for s in assistant["samples"]]], ("q",),
                               len(assistant["joints"]), "assistant.joints",
                               ("assistant", "samples"), per_item=True)
        if f is not None:
            return f
    return _trajectory_fault(plan["trajectories"], known)


def _joints_fault(joints: list[str], known: set[str], at: _Path) -> Fault | None:
    for k, n in enumerate(joints):
        if n not in known:
            return Fault((*at, k), "a joint of joint_names", show(n))
    return None


def _lengths_fault(columns: list[list], keys: tuple[str, ...], n: int, whose: str,
                   at: _Path, per_item: bool = False) -> Fault | None:
    """The first array of ``columns[c]`` whose length is not ``n``. Without
    ``per_item``, ``columns[c]`` is the array of rows ``at.keys[c]``; with it, the
    rows are ``at[k].keys[c]``."""
    first: tuple[int, int] | None = None
    for c, rows in enumerate(columns):
        if set(map(len, rows)) - {n}:
            k = next(k for k, r in enumerate(rows) if len(r) != n)
            if first is None or k < first[0]:
                first = (k, c)
    if first is None:
        return None
    k, c = first
    path = (*at, k, keys[c]) if per_item else (*at, keys[c], k)
    row = columns[c][k]
    return Fault(path, f"{n} numbers (one per {whose})", show(row))


def _trajectory_fault(trajectories: dict[str, Any], known: set[str]) -> Fault | None:
    ref: tuple[str, np.ndarray] | None = None
    for robot, tr in trajectories.items():
        at = ("trajectories", robot)
        for k, n in enumerate(tr["joint_names"]):
            if f"{robot}/{n}" not in known:
                return Fault((*at, "joint_names", k), f"a joint of {json.dumps(robot)} in "
                             "joint_names (without the robot's prefix)", show(n))
        points = tr["points"]
        f = _lengths_fault([[p[key] for p in points] for key in
                            ("positions", "velocities", "accelerations")],
                           ("positions", "velocities", "accelerations"),
                           len(tr["joint_names"]), f"{json_path(at)}.joint_names",
                           (*at, "points"), per_item=True)
        if f is not None:
            return f
        t = np.array([p["time_from_start"] for p in points])
        back = np.flatnonzero(np.diff(t) <= 0)
        if len(back):
            k = int(back[0]) + 1
            return Fault((*at, "points", k, "time_from_start"),
                         f"a time after the previous point's ({t[k - 1]} s)", show(t[k]))
        if ref is None:
            ref = (robot, t)
            continue
        other, t_ref = ref
        if len(t) != len(t_ref):
            return Fault((*at, "points"), f"{len(t_ref)} points (as many as "
                         f"trajectories.{other}.points: the robots share one clock)",
                         show(points))
        off = np.flatnonzero(np.abs(t - t_ref) > TIME_TOLERANCE)
        if len(off):
            k = int(off[0])
            return Fault((*at, "points", k, "time_from_start"),
                         f"{t_ref[k]} s (the time of trajectories.{other}.points[{k}]: the "
                         "robots share one clock)", show(float(t[k])))
    return None
