"""The long arrays of a plan file, checked a column at a time.

Most of a plan file is a few long arrays of records (trajectory points, samples,
the assistant's steps, grasps, segments). ``jsonschema`` value by value costs
seconds on them, so :func:`check_column` checks their records against the same
subschemas one column at a time: Python's type of every value (which catches
``true`` or ``"0.5"`` in a positions array, which numpy would accept), then sums
and numpy for the numbers. The subschemas may use only the keywords in
:data:`COLUMN_KEYWORDS` (:func:`assert_column_schema` says so at import).
Also the small renderings the plan reader's messages use (:func:`show`,
:func:`describe`).
"""

from __future__ import annotations

import bisect
import itertools
import json
import math
import operator
import re
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

_Path = tuple[str | int, ...]


def json_path(path: Sequence[str | int]) -> str:
    """``("trajectories", "master", "points", 3)`` -> ``trajectories.master.points[3]``."""
    out = ""
    for k in path:
        if isinstance(k, int):
            out += f"[{k}]"
        elif re.fullmatch(r"[A-Za-z0-9_+\-]+", k):
            out += f".{k}" if out else k
        else:
            out += f"[{json.dumps(k)}]"
    return out or "(top level)"


def show(v: Any) -> str:
    """A short rendering of a JSON value for a message (one line, printable)."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        if abs(v) < 10**30:
            return str(v)
        digits = f"an integer of {len(str(abs(v)))} digits"
        return digits if fits_float(v) else f"{digits} (beyond the range of numbers)"
    if isinstance(v, float):
        if math.isnan(v):
            return "NaN"
        if math.isinf(v):
            return "Infinity" if v > 0 else "-Infinity"
        return repr(float(v))  # (a numpy float too)
    if isinstance(v, str):
        text = json.dumps(v[:40]) + ("…" if len(v) > 40 else "")
        return f"the string {text}"
    if isinstance(v, list):
        return f"an array of {len(v)} item{'' if len(v) == 1 else 's'}"
    if isinstance(v, dict):
        if not v:
            return "an empty object"
        keys = ", ".join(json_path((k,)) for k in itertools.islice(v, 4))
        return f"an object (keys {keys}{', …' if len(v) > 4 else ''})"
    return type(v).__name__


def fits_float(v: int) -> bool:
    """An integer that a float can hold (numpy and the validator compute in floats)."""
    try:
        float(v)
    except OverflowError:
        return False
    return True


def describe(schema: dict[str, Any]) -> str:
    """What a value of ``schema`` looks like, in words."""
    if "description" in schema:
        return schema["description"]
    if "const" in schema:
        return json.dumps(schema["const"])
    if "enum" in schema:
        return "one of " + ", ".join(json.dumps(x) for x in schema["enum"])
    words = {"number": "a finite number", "integer": "an integer", "string": "a string",
             "boolean": "true or false", "null": "null", "array": "an array",
             "object": "an object"}
    types = schema.get("type")
    if types is None:
        return "a valid value"
    text = " or ".join(words[t] for t in ([types] if isinstance(types, str) else types))
    for key, op in (("minimum", "≥"), ("exclusiveMinimum", ">"), ("maximum", "≤")):
        if key in schema:
            text += f" {op} {schema[key]}"
    return text


_PY_TYPES: dict[str, tuple[type, ...]] = {
    "number": (int, float), "integer": (int,), "string": (str,), "boolean": (bool,),
    "null": (type(None),), "array": (list,), "object": (dict,)}


_RANGE_KEYWORDS = {"minimum", "exclusiveMinimum", "maximum"}


COLUMN_KEYWORDS = {"type", "properties", "required", "additionalProperties", "items",
                    "minItems", "maxItems", "minimum", "exclusiveMinimum", "maximum",
                    "minLength", "enum", "description"}


#: A failure in a column: (index of the value, path inside it, expected, got).
ColumnFault = tuple[int, _Path, str, str]


def check_column(schema: dict[str, Any], values: list) -> ColumnFault | None:
    """The first of ``values`` (in order; inside it, the first place in the file's
    order) that breaks ``schema``, or None. ``schema`` uses only COLUMN_KEYWORDS
    and states its type; an object's keys are its properties, its ``required`` ones
    in every record."""
    own: ColumnFault | None = None
    kind = schema["type"]
    allowed = _PY_TYPES[kind]
    if not set(map(type, values)) <= set(allowed):
        i = next(i for i, v in enumerate(values) if type(v) not in allowed)
        own = (i, (), describe(schema), show(values[i]))
        values = values[:i]
    if kind in ("number", "integer"):
        bad = _first_bad_number(schema, values)
        if bad is not None:
            return (bad, (), describe(schema), show(values[bad]))
    elif kind == "string":
        for i, v in enumerate(values):
            if len(v) < schema.get("minLength", 0) or ("enum" in schema and v not in schema[
                    "enum"]):
                return (i, (), describe(schema), show(v))
    elif kind == "array":
        return _check_arrays(schema, values) or own
    elif kind == "object":
        return _check_objects(schema, values) or own
    return own


def _first_bad_number(schema: dict[str, Any], values: list) -> int | None:
    """The index of the first of ``values`` (ints and floats) that is not finite or
    out of the schema's range, or None."""
    try:  # the common case, quickly: a finite sum means finite numbers
        if math.isfinite(sum(values)) and _in_range(schema, values):
            return None
        a = np.asarray(values, dtype=float)
    except OverflowError:  # an integer beyond float range (or a sum beyond it)
        big = [i for i, v in enumerate(values) if not fits_float(v)]
        if big:
            return big[0]
        a = np.asarray(values, dtype=float)
    return _first_bad_in(schema, a)


def _in_range(schema: dict[str, Any], values: list) -> bool:
    if not values or not _RANGE_KEYWORDS & schema.keys():
        return True
    lo, hi = min(values), max(values)
    return (lo >= schema.get("minimum", -math.inf) and hi <= schema.get("maximum", math.inf)
            and lo > schema.get("exclusiveMinimum", -math.inf))


def _first_bad_in(schema: dict[str, Any], a: np.ndarray) -> int | None:
    bad = ~np.isfinite(a)
    if "minimum" in schema:
        bad |= a < schema["minimum"]
    if "exclusiveMinimum" in schema:
        bad |= a <= schema["exclusiveMinimum"]
    if "maximum" in schema:
        bad |= a > schema["maximum"]
    if "enum" in schema:
        bad |= ~np.isin(a, schema["enum"])
    return int(np.argmax(bad)) if bad.any() else None


def _check_arrays(schema: dict[str, Any], values: list[list]) -> ColumnFault | None:
    own: ColumnFault | None = None
    lens = list(map(len, values))
    lo, hi = schema.get("minItems", 0), schema.get("maxItems", math.inf)
    if lens and (min(lens) < lo or max(lens) > hi):
        i = next(i for i, n in enumerate(lens) if not lo <= n <= hi)
        own = (i, (), describe(schema) if "description" in schema else
               f"an array of {lo} to {hi} items", show(values[i]))
        values, lens = values[:i], lens[:i]
    inner = _check_numbers_2d(schema["items"], values, lens)
    if inner is False:  # not rows of numbers of one length: item by item
        flat = list(itertools.chain.from_iterable(values))
        inner = check_column(schema["items"], flat) if flat else None
    if inner is None:
        return own
    k, rel, expected, got = inner
    ends = list(itertools.accumulate(lens))
    j = bisect.bisect_right(ends, k)  # the value that holds flat item k
    return (j, (k - (ends[j - 1] if j else 0), *rel), expected, got)


def _check_numbers_2d(item: dict[str, Any], rows: list[list], lens: list[int]
                      ) -> ColumnFault | Literal[False] | None:
    """Rows of numbers of one length without a range (positions, waypoints, poses),
    checked at once; False when that does not apply (then item by item)."""
    if item["type"] not in ("number", "integer") or not lens or min(lens) != max(lens):
        return False
    allowed = _PY_TYPES[item["type"]]
    if not set(map(type, itertools.chain.from_iterable(rows))) <= set(allowed):
        return False
    if _RANGE_KEYWORDS & item.keys():
        return False
    try:  # the common case, quickly: a finite sum means finite numbers
        if math.isfinite(sum(map(sum, rows))):
            return None
        a = np.asarray(rows, dtype=float)
    except OverflowError:
        return False
    k = _first_bad_in(item, a.ravel())
    if k is None:
        return None
    v = rows[k // lens[0]][k % lens[0]]
    return (k, (), describe(item), show(v))


def _check_objects(schema: dict[str, Any], values: list[dict]) -> ColumnFault | None:
    """Records: the schema's required keys in each, no other keys than its properties;
    each key's column (the records that have it) checked against its property."""
    props: dict[str, dict] = schema["properties"]
    keys = set(props)
    required = set(schema.get("required", props))
    own: ColumnFault | None = None
    if not all(map(operator.eq, map(dict.keys, values), itertools.repeat(keys))):
        i = next((i for i, v in enumerate(values)
                  if not required <= v.keys() <= keys), None)
        if i is not None:
            missing = [k for k in props if k in required and k not in values[i]]
            if missing:
                own = (i, (missing[0],), describe(props[missing[0]]),
                       "nothing (the key is missing)")
            else:
                extra = next(k for k in values[i] if k not in keys)
                own = (i, (extra,), f"only the keys {', '.join(props)}", "an unknown key")
            values = values[:i]
    best: tuple[tuple[int, int], ColumnFault] | None = None
    for name, sub in props.items():
        if name in required:
            at, column = None, list(map(operator.itemgetter(name), values))
        else:  # an optional key: the records that have it
            at = [j for j, v in enumerate(values) if name in v]
            column = [values[j][name] for j in at]
        c = check_column(sub, column)
        if c is not None:
            j, rel, expected, got = c
            j = j if at is None else at[j]
            rank = (j, list(values[j]).index(name))
            if best is None or rank < best[0]:
                best = (rank, (j, (name, *rel), expected, got))
    return best[1] if best is not None else own


def assert_column_schema(schema: dict[str, Any], where: str) -> None:
    """BULK item schemas must be ones check_column knows how to check."""
    unknown = set(schema) - COLUMN_KEYWORDS
    if unknown or not isinstance(schema.get("type"), str):
        raise TypeError(f"plan schema at {where}: {sorted(unknown) or 'not one type'} is not "
                        "checked column by column")
    if "items" in schema:
        assert_column_schema(schema["items"], where + "[]")
    if "properties" in schema:
        if not set(schema.get("required", ())) <= set(schema["properties"]) or schema.get(
                "additionalProperties", True) is not False:
            raise TypeError(f"plan schema at {where}: a record's keys must be its properties")
        for k, sub in schema["properties"].items():
            assert_column_schema(sub, f"{where}.{k}")
