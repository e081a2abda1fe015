"""Typed conversion of parsed YAML into frozen dataclasses, and the JSON Schema
of the same types.

One description serves both: each dataclass field may carry :func:`spec`
metadata (a doc string, a unit, bounds). Conversion walks the type hints and
raises :class:`~tamp_tether.errors.ScenarioError` with the dotted key path of
the first bad value. Values with units accept a plain number in SI units or a
string with an explicit unit (``"30 deg"``, ``"325 mm"``).
"""

from __future__ import annotations

import dataclasses
import math
import re
import types
import typing
from collections.abc import Callable, Mapping
from typing import Any, Literal, get_args, get_origin

from tamp_tether.errors import ScenarioError

# unit -> accepted spellings with their factor to the SI unit
_UNIT_FACTORS: dict[str, dict[str, float]] = {
    "m": {"m": 1.0, "cm": 0.01, "mm": 0.001},
    "rad": {"rad": 1.0, "deg": math.pi / 180.0},
    "s": {"s": 1.0, "ms": 0.001},
    "kg": {"kg": 1.0, "g": 0.001},
    "N": {"N": 1.0},
    "m/s": {"m/s": 1.0},
}
_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-z/]+)\s*$")
_UNIT_NAMES = {"m": "a length", "rad": "an angle", "s": "a time", "kg": "a mass", "N": "a force"}


def spec(
    doc: str = "",
    *,
    default: Any = dataclasses.MISSING,
    unit: str | None = None,
    gt: float | None = None,
    ge: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    internal: bool = False,
) -> Any:
    """A dataclass field with schema metadata.

    Args:
        doc: One line for the JSON Schema and error messages.
        default: Default value (tuples and dicts are fine: fields are frozen).
        unit: SI unit of the number(s) in this field ("m", "rad", "s", "kg").
        gt, ge, le, lt: Bounds on the number(s), in SI units.
        internal: Not read from YAML (filled in by the loader).
    """
    md = {"doc": doc, "unit": unit, "gt": gt, "ge": ge, "le": le, "lt": lt, "internal": internal}
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata=md)
    if isinstance(default, (dict, list)):
        value = default
        return dataclasses.field(default_factory=lambda: type(value)(value), metadata=md)
    return dataclasses.field(default=default, metadata=md)


OriginFn = Callable[[str], str]


def _short(v: Any) -> str:
    try:
        s = repr(v)
    except ValueError:  # an integer too long to print (YAML 0x... has no digit limit)
        return f"an integer of {v.bit_length()} bits" if isinstance(v, int) else "?"
    return s if len(s) <= 60 else s[:57] + "..."


def _bounds_text(md: dict[str, Any]) -> str:
    parts = []
    for key, sym in (("gt", ">"), ("ge", ">="), ("le", "<="), ("lt", "<")):
        b = md.get(key)
        if b is not None:
            parts.append(f"{sym} {b}" if isinstance(b, int) else f"{sym} {b:g}")
    return " and ".join(parts)


def _describe(tp: Any, md: dict[str, Any]) -> str:
    """Human description of what a value of type ``tp`` looks like."""
    unit = md.get("unit")
    origin, args = get_origin(tp), get_args(tp)
    if tp is float:
        what = _UNIT_NAMES.get(unit, "a number") if unit else "a number"
        b = _bounds_text(md)
        return f"{what}{f' [{unit}]' if unit else ''}{f' {b}' if b else ''}"
    if tp is int:
        b = _bounds_text(md)
        return f"an integer{f' {b}' if b else ''}"
    if tp is str:
        return "a string"
    if tp is bool:
        return "true or false"
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_describe(args[0], md).removeprefix('a ').removeprefix('an ')}s"
        inner = _describe(args[0], md)
        inner = inner.removeprefix("a ").removeprefix("an ")
        return f"a list of {len(args)} {inner}s"
    if origin is dict:
        return "a mapping"
    if dataclasses.is_dataclass(tp):
        return f"a mapping with keys {', '.join(_yaml_fields(tp))}"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a, md) for a in args if a is not type(None))
    return str(tp)


def _yaml_fields(cls: Any) -> list[str]:
    return [f.name for f in dataclasses.fields(cls) if not f.metadata.get("internal")]


def _number(raw: Any, md: dict[str, Any], key: str, origin: OriginFn, tp: Any) -> float:
    unit = md.get("unit")
    value: float
    if isinstance(raw, bool) or raw is None:
        raise ScenarioError(origin(key), key, _describe(tp, md), _short(raw))
    if isinstance(raw, (int, float)):
        try:
            value = float(raw)
        except OverflowError:  # an integer beyond any float
            raise ScenarioError(origin(key), key, _describe(tp, md), _short(raw)) from None
    elif isinstance(raw, str) and unit:
        m = _QUANTITY.match(raw)
        factors = _UNIT_FACTORS.get(unit, {unit: 1.0})
        if not m or m.group(2) not in factors:
            accepted = ", ".join(f"'<number> {u}'" for u in factors)
            raise ScenarioError(
                origin(key), key, f"{_describe(tp, md)}: a number in {unit} or {accepted}",
                _short(raw),
            )
        value = float(m.group(1)) * factors[m.group(2)]
    else:
        raise ScenarioError(origin(key), key, _describe(tp, md), _short(raw))
    if not math.isfinite(value):
        raise ScenarioError(origin(key), key, _describe(tp, md), _short(raw))
    for bound, ok in (
        ("gt", lambda v, b: v > b),
        ("ge", lambda v, b: v >= b),
        ("le", lambda v, b: v <= b),
        ("lt", lambda v, b: v < b),
    ):
        b = md.get(bound)
        if b is not None and not ok(value, b):
            raise ScenarioError(origin(key), key, _describe(tp, md), _short(raw))
    return value


def convert(tp: Any, raw: Any, key: str, origin: OriginFn, md: dict[str, Any] | None = None) -> Any:
    """Convert ``raw`` (parsed YAML) to type ``tp``; ``key`` is its dotted path."""
    md = md or {}
    o, args = get_origin(tp), get_args(tp)
    if o in (typing.Union, types.UnionType):
        if raw is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return convert(inner, raw, key, origin, md)
    if tp is Any:
        return raw
    if tp is float:
        return _number(raw, md, key, origin, tp)
    if tp is int:
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise ScenarioError(origin(key), key, _describe(tp, md), _short(raw))
        _number(raw, md, key, origin, tp)
        return raw
    if tp is str:
        if not isinstance(raw, str) or not raw:
            raise ScenarioError(origin(key), key, "a non-empty string", _short(raw))
        return raw
    if tp is bool:
        if not isinstance(raw, bool):
            raise ScenarioError(origin(key), key, _describe(tp, md), _short(raw))
        return raw
    if o is Literal:
        if raw not in args or isinstance(raw, bool):
            raise ScenarioError(origin(key), key, _describe(tp, md), _short(raw))
        return raw
    if o is tuple:
        if not isinstance(raw, (list, tuple)):
            raise ScenarioError(origin(key), key, _describe(tp, md), _short(raw))
        if len(args) == 2 and args[1] is Ellipsis:
            items = [convert(args[0], v, f"{key}[{i}]", origin, md) for i, v in enumerate(raw)]
            return tuple(items)
        if len(raw) != len(args):
            raise ScenarioError(origin(key), key, _describe(tp, md), _short(raw))
        return tuple(convert(a, v, f"{key}[{i}]", origin, md) for i, (a, v) in
                     enumerate(zip(args, raw, strict=True)))
    if o in (dict, Mapping):
        if not isinstance(raw, dict):
            raise ScenarioError(origin(key), key, _describe(tp, md), _short(raw))
        _, vt = args
        out = {}
        for k, v in raw.items():
            if not isinstance(k, str):
                raise ScenarioError(origin(key), f"{key}.{k}", "string keys", _short(k))
            out[k] = convert(vt, v, f"{key}.{k}", origin, md)
        return types.MappingProxyType(out)
    if dataclasses.is_dataclass(tp):
        return convert_dataclass(tp, raw, key, origin)
    raise TypeError(f"schema type not supported: {tp!r}")


def convert_dataclass(cls: Any, raw: Any, key: str, origin: OriginFn, **internal: Any) -> Any:
    """Build dataclass ``cls`` from a mapping; unknown keys are errors."""
    where = key or "top level"
    if not isinstance(raw, dict):
        raise ScenarioError(origin(key), key, _describe(cls, {}), _short(raw))
    hints = typing.get_type_hints(cls)
    known = _yaml_fields(cls)
    for k in raw:
        if k not in known:
            sub = f"{key}.{k}" if key else str(k)
            raise ScenarioError(
                origin(sub), sub,
                f"a known key at {where} (one of: {', '.join(known)})", "an unknown key",
            )
    kwargs: dict[str, Any] = dict(internal)
    for f in dataclasses.fields(cls):
        if f.metadata.get("internal"):
            continue
        sub = f"{key}.{f.name}" if key else f.name
        if f.name in raw:
            kwargs[f.name] = convert(hints[f.name], raw[f.name], sub, origin, dict(f.metadata))
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            what = _describe(hints[f.name], f.metadata)
            raise ScenarioError(origin(key), sub, f"a value ({what})",
                                "nothing (the key is missing)")
    return cls(**kwargs)


def json_schema(cls: Any) -> dict[str, Any]:
    """JSON Schema (draft 2020-12) of a dataclass tree, for editors."""

    def number(md: dict[str, Any], integer: bool = False) -> dict[str, Any]:
        s: dict[str, Any] = {"type": "integer" if integer else "number"}
        for k, jk in (("gt", "exclusiveMinimum"), ("ge", "minimum"),
                      ("le", "maximum"), ("lt", "exclusiveMaximum")):
            if md.get(k) is not None:
                s[jk] = md[k]
        unit = md.get("unit")
        if unit and not integer:
            units = "|".join(_UNIT_FACTORS.get(unit, {unit: 1})).replace("/", "\\/")
            quantity = {"type": "string", "pattern": rf"^\s*[-+]?[0-9.eE+-]+\s*({units})\s*$"}
            return {"anyOf": [s, quantity], "description": f"[{unit}]"}
        return s

    def of(tp: Any, md: dict[str, Any]) -> dict[str, Any]:
        o, args = get_origin(tp), get_args(tp)
        if o in (typing.Union, types.UnionType):
            inner = [of(a, md) for a in args if a is not type(None)]
            return {"anyOf": [*inner, {"type": "null"}]}
        if tp is Any:
            return {}
        if tp is float:
            return number(md)
        if tp is int:
            return number(md, integer=True)
        if tp is str:
            return {"type": "string", "minLength": 1}
        if tp is bool:
            return {"type": "boolean"}
        if o is Literal:
            return {"enum": list(args)}
        if o is tuple:
            if len(args) == 2 and args[1] is Ellipsis:
                return {"type": "array", "items": of(args[0], md)}
            return {"type": "array", "prefixItems": [of(a, md) for a in args],
                    "minItems": len(args), "maxItems": len(args)}
        if o in (dict, Mapping):
            return {"type": "object", "additionalProperties": of(args[1], md)}
        if dataclasses.is_dataclass(tp):
            hints = typing.get_type_hints(tp)
            props, required = {}, []
            for f in dataclasses.fields(tp):
                if f.metadata.get("internal"):
                    continue
                p = of(hints[f.name], dict(f.metadata))
                if f.metadata.get("doc"):
                    p["description"] = (f.metadata["doc"] + " " + p.get("description", "")).strip()
                props[f.name] = p
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                    required.append(f.name)
            out: dict[str, Any] = {"type": "object", "properties": props,
                                   "additionalProperties": False}
            if required:
                out["required"] = required
            if tp.__doc__:
                out["description"] = tp.__doc__.strip().splitlines()[0]
            return out
        raise TypeError(f"schema type not supported: {tp!r}")

    schema = of(cls, {})
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    return schema
