"""The random-task suite (``tamp-tether bench --random N``): draw tasks, report.

:func:`draw_tasks` writes N scenario files, each a self-contained copy of the
base workcell (its ``extends`` chain merged, file paths made absolute) with a
task of K goals drawn from one ``numpy.random.Generator`` seeded with S. A
pose is a table pose (tool resting face down: z = table top + the depth of
the tool below its frame, roll = pitch = 0, any yaw) anywhere on the table
top, kept only when ``check`` with the ``tms+ams`` method (what the four-arm
planner sees) accepts it: graspable by a master hand, resting, no collision.
The start is drawn the same way. A suite file (format in ``docs/benchmark.md``)
may add, per task, boxes on the table, a tool variant and a balancer anchor.

The files depend on N, S, K and the suite file only: the same inputs write the
same bytes. :func:`summarize` and :func:`format_summary` make the report the
bench prints after its table: per method ○/Δ/× counts, the ratio "tms+ams ○ /
tasks where tms plans" and the × reasons grouped.
"""

from __future__ import annotations

import logging
import math
import re
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tamp_tether.errors import ScenarioError, TampTetherError

log = logging.getLogger(__name__)

#: The method whose view of the master decides which poses are kept.
CHECK_METHOD = "tms+ams"
#: Draws per pose (and per variant) before the suite gives up.
MAX_ATTEMPTS = 400
#: Kept clear of the table's edges by a drawn pose's origin [m].
EDGE_MARGIN = 0.05
SUITE_KEYS = ("base", "obstacles", "tools", "anchors")
OBSTACLE_KEYS = ("count", "size")


@dataclass(frozen=True)
class SuiteSpec:
    """A suite file, validated.

    Attributes:
        file: The suite file ("" for none).
        base: The base workcell scenario.
        obstacle_count: Boxes per task, drawn uniformly in [lo, hi].
        obstacle_size: Smallest and largest box edges [m].
        tools: Tool variants: mappings merged into the base's ``tool`` block
            (``{}`` keeps the base's tool); one drawn per task.
        anchors: Balancer anchor positions [m] (``gadget.anchor``); one drawn per task
            (empty: the base's).
    """

    file: str
    base: Path
    obstacle_count: tuple[int, int] = (0, 0)
    obstacle_size: tuple[tuple[float, float, float], tuple[float, float, float]] = (
        (0.05, 0.05, 0.05), (0.10, 0.10, 0.10))
    tools: tuple[dict, ...] = ({},)
    anchors: tuple[tuple[float, float, float], ...] = ()


def default_base() -> Path:
    from tamp_tether.scenario.paths import shipped_scenarios

    return shipped_scenarios() / "balancer" / "workcell.yaml"


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _vec(v: Any, n: int) -> bool:
    return isinstance(v, list) and len(v) == n and all(_number(x) for x in v)


def load_suite(path: str | Path | None) -> SuiteSpec:
    """Read and validate a suite file (None: the plain workcell, no variants).

    Raises:
        ScenarioError: naming the file and the key (exit 2).
    """
    if path is None:
        return SuiteSpec("", default_base())
    from tamp_tether.scenario.safeyaml import read_yaml

    p = Path(path)
    f = str(p)
    if not p.is_file():
        raise ScenarioError(f, "--suite", "an existing suite file", "not found")
    raw = read_yaml(p)
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ScenarioError(f, "", "a YAML mapping at the top level", type(raw).__name__)
    for k in raw:
        if k not in SUITE_KEYS:
            raise ScenarioError(f, str(k), f"one of the keys {', '.join(SUITE_KEYS)}",
                                "an unknown key")
    base = default_base()
    if "base" in raw:
        if not isinstance(raw["base"], str) or not raw["base"]:
            raise ScenarioError(f, "base", "a path to a scenario file (relative to the "
                                "suite file)", repr(raw["base"]))
        base = (p.parent / raw["base"]).resolve()
        if not base.is_file():
            raise ScenarioError(f, "base", "an existing scenario file", str(base))
    count, size = (0, 0), SuiteSpec.obstacle_size
    obs = raw.get("obstacles")
    if obs is not None:
        if not isinstance(obs, dict):
            raise ScenarioError(f, "obstacles", "a mapping with count and size",
                                type(obs).__name__)
        for k in obs:
            if k not in OBSTACLE_KEYS:
                raise ScenarioError(f, f"obstacles.{k}",
                                    f"one of the keys {', '.join(OBSTACLE_KEYS)}",
                                    "an unknown key")
        c = obs.get("count", [0, 0])
        if isinstance(c, int) and not isinstance(c, bool):
            c = [c, c]
        if not (isinstance(c, list) and len(c) == 2 and all(
                isinstance(x, int) and not isinstance(x, bool) for x in c)
                and 0 <= c[0] <= c[1] <= 10):
            raise ScenarioError(f, "obstacles.count", "an integer or [lo, hi] with "
                                "0 <= lo <= hi <= 10", repr(c))
        count = (c[0], c[1])
        s = obs.get("size", [list(size[0]), list(size[1])])
        if _vec(s, 3):
            s = [s, s]
        if not (isinstance(s, list) and len(s) == 2 and all(_vec(x, 3) for x in s)
                and all(0 < a <= b for a, b in zip(s[0], s[1], strict=True))):
            raise ScenarioError(f, "obstacles.size", "[x, y, z] or [[smallest x, y, z], "
                                "[largest x, y, z]] in m, 0 < smallest <= largest", repr(s))
        size = (tuple(map(float, s[0])), tuple(map(float, s[1])))
    tools: tuple[dict, ...] = ({},)
    if "tools" in raw:
        t = raw["tools"]
        if not (isinstance(t, list) and t):
            raise ScenarioError(f, "tools", "a non-empty list of tool variants", repr(t))
        out = []
        for i, v in enumerate(t):
            out.append(_tool_variant(v, p, f"tools[{i}]"))
        tools = tuple(out)
    anchors: tuple[tuple[float, float, float], ...] = ()
    if "anchors" in raw:
        a = raw["anchors"]
        if not (isinstance(a, list) and a and all(_vec(x, 3) for x in a)):
            raise ScenarioError(f, "anchors", "a non-empty list of [x, y, z] positions "
                                "in m", repr(a)[:80])
        anchors = tuple(tuple(map(float, x)) for x in a)
    return SuiteSpec(f, base, count, size, tools, anchors)


def _tool_variant(v: Any, suite: Path, key: str) -> dict:
    """``{}`` (the base's tool), ``{scenario: FILE}`` (that file's ``tool`` block), or
    overrides of the base's tool block (``shapes``, ``cable_attach``, ``mass``, ``com``)."""
    f = str(suite)
    if not isinstance(v, dict):
        raise ScenarioError(f, key, "a mapping: {} , {scenario: FILE} or tool keys "
                            "(shapes, cable_attach, mass, com)", type(v).__name__)
    if "scenario" in v:
        if set(v) != {"scenario"} or not isinstance(v["scenario"], str):
            raise ScenarioError(f, f"{key}.scenario", "{scenario: FILE} alone, FILE "
                                "relative to the suite file", repr(v)[:80])
        from tamp_tether.scenario.loader import merged_mapping

        src = (suite.parent / v["scenario"]).resolve()
        if not src.is_file():
            raise ScenarioError(f, f"{key}.scenario", "an existing scenario file", str(src))
        raw = merged_mapping(src)
        if not isinstance(raw.get("tool"), dict):
            raise ScenarioError(f, f"{key}.scenario", "a scenario with a tool block", str(src))
        return {"__replace__": raw["tool"]}
    allowed = ("shapes", "cable_attach", "mass", "com")
    for k in v:
        if k not in allowed:
            raise ScenarioError(f, f"{key}.{k}", f"one of the keys {', '.join(allowed)} "
                                "(or scenario alone)", "an unknown key")
    return dict(v)


def _base_raw(base: Path) -> dict:
    """The base scenario's merged content, file paths absolute."""
    from tamp_tether.scenario.loader import merged_mapping
    from tamp_tether.scenario.paths import find_scenario

    raw = merged_mapping(find_scenario(base))
    raw.pop("extends", None)
    return raw


def _pose_raw(T: tuple[float, float, float, float]) -> dict:
    x, y, z, yaw = T
    return {"xyz": [x, y, z], "rpy": [0.0, 0.0, yaw]}


def _r(v: float, nd: int = 4) -> float:
    return float(round(float(v), nd)) + 0.0  # no -0.0 in the files


def _draw_variant(rng: np.random.Generator, spec: SuiteSpec, base: dict, table) -> dict:
    """The base content with this task's obstacles, tool and anchor."""
    import copy

    raw = copy.deepcopy(base)
    tool = spec.tools[int(rng.integers(len(spec.tools)))] if len(spec.tools) > 1 \
        else spec.tools[0]
    if "__replace__" in tool:
        raw["tool"] = copy.deepcopy(tool["__replace__"])
    else:
        raw["tool"] = {**raw["tool"], **copy.deepcopy(tool)}
    if spec.anchors:
        a = spec.anchors[int(rng.integers(len(spec.anchors)))]
        raw.setdefault("gadget", {})["anchor"] = list(a)
    lo, hi = spec.obstacle_count
    n = int(rng.integers(lo, hi + 1)) if hi > 0 else 0
    boxes = []
    (x0, x1), (y0, y1) = table.x_range, table.y_range
    smin, smax = np.array(spec.obstacle_size[0]), np.array(spec.obstacle_size[1])
    for i in range(n):
        s = smin + (smax - smin) * rng.random(3)
        x = rng.uniform(x0 + s.max() / 2, x1 - s.max() / 2)
        y = rng.uniform(y0 + s.max() / 2, y1 - s.max() / 2)
        yaw = rng.uniform(-math.pi, math.pi)
        boxes.append({"name": f"box{i}", "shape": "box", "size": [_r(v) for v in s],
                      "pose": {"xyz": [_r(x), _r(y), _r(table.top + s[2] / 2)],
                               "rpy": [0.0, 0.0, _r(yaw)]}})
    if boxes:
        raw.setdefault("workcell", {})
        raw["workcell"]["obstacles"] = [*raw["workcell"].get("obstacles", []), *boxes]
    return raw


def _dump(raw: dict) -> str:
    return yaml.safe_dump(raw, sort_keys=False, default_flow_style=None, width=100,
                          allow_unicode=True)


def _write(path: Path, raw: dict, header: str) -> None:
    path.write_text(header + _dump(raw), encoding="utf-8")


def _load(path: Path):
    from tamp_tether.scenario import load_scenario

    return load_scenario(path)


def _pose_ok(world, pose: tuple[float, float, float, float]) -> bool:
    """Whether ``check`` (method tms+ams) accepts the tool resting at ``pose`` in the
    cell of ``world``."""
    from tamp_tether.check import CheckOptions, check_scenario
    from tamp_tether.scenario.schema import Pose, TaskSpec

    x, y, z, yaw = pose
    task = TaskSpec({"p": Pose((x, y, z), (0.0, 0.0, yaw))}, "p", ("p",))
    try:
        report = check_scenario(world.with_task(task), CheckOptions(method=CHECK_METHOD))
    except TampTetherError as exc:
        log.debug("pose %s rejected: %s", pose, exc)
        return False
    return report.ok


def draw_tasks(n: int, seed: int, goals: int, out: Path, spec: SuiteSpec | None = None,
               tally: Counter | None = None) -> list[Path]:
    """Write ``n`` random tasks of ``goals`` goals into ``out`` (``random_000.yaml`` …).

    Args:
        n: Number of tasks.
        seed: Seed of the one ``numpy.random.Generator`` every draw comes from.
        goals: Goals per task.
        out: Folder to write into (made if missing).
        spec: The suite (None: the base workcell, no variants).
        tally: When given, counts the draw's work: ``variants`` (cells drawn, those
            whose world does not build included) and ``poses`` (candidate poses
            given to ``check``). The draw is the same with or without it.

    Returns:
        The scenario files, in order.

    Raises:
        ScenarioError: the suite's base or a variant does not load, or no pose that
            ``check`` accepts was found in ``MAX_ATTEMPTS`` draws.
    """
    from tamp_tether.world import build_world

    spec = spec or load_suite(None)
    out.mkdir(parents=True, exist_ok=True)
    base = _base_raw(spec.base)
    rng = np.random.default_rng(seed)
    paths = []
    base_sc = _load(spec.base)
    table = build_world(base_sc).table
    for t in range(n):
        name = f"random_{t:03d}"
        path = out / f"{name}.yaml"
        header = (f"# Random task {t} of the suite: --random {n} --seed {seed} --goals {goals}"
                  f"{' --suite ' + Path(spec.file).name if spec.file else ''}.\n"
                  f"# Base: {spec.base.name}; written by tamp_tether.suite.draw_tasks.\n")
        for attempt in range(MAX_ATTEMPTS):
            if tally is not None:
                tally["variants"] += 1
            raw = _draw_variant(rng, spec, base, table)
            raw["name"] = name
            _write(path, raw, header)
            try:
                world = build_world(_load(path))
                break
            except TampTetherError as exc:
                log.info("%s: variant %d rejected: %s", name, attempt, exc)
        else:
            raise ScenarioError(spec.file or str(spec.base), "obstacles",
                                f"variants whose world builds ({MAX_ATTEMPTS} draws failed)")
        top, depth = world.table.top, -float(world.tool.hull_points[:, 2].min())
        (x0, x1), (y0, y1) = table.x_range, table.y_range
        poses = []
        for k in range(goals + 1):
            for _ in range(MAX_ATTEMPTS):
                pose = (_r(rng.uniform(x0 + EDGE_MARGIN, x1 - EDGE_MARGIN)),
                        _r(rng.uniform(y0 + EDGE_MARGIN, y1 - EDGE_MARGIN)),
                        _r(top + depth, 6), _r(rng.uniform(-math.pi, math.pi)))
                if tally is not None:
                    tally["poses"] += 1
                if _pose_ok(world, pose):
                    poses.append(pose)
                    break
            else:
                raise ScenarioError(str(path), "task.poses", f"a pose that check accepts "
                                    f"within {MAX_ATTEMPTS} draws (pose {k})")
        names = ["start", *(f"goal{i + 1}" for i in range(goals))]
        raw["task"] = {"poses": {nm: _pose_raw(p) for nm, p in zip(names, poses, strict=True)},
                       "start": "start", "goals": names[1:]}
        _write(path, raw, header)
        paths.append(path)
    return paths


def summarize(results: list, rows: dict, methods: list[str]) -> dict:
    """Per method ○/Δ/× run counts, the ratio and the × reasons grouped."""
    counts = {m: {s: sum(r.method == m and r.symbol == s for r in results)
                  for s in ("○", "Δ", "×")} for m in methods}
    ratio = None
    if "tms" in methods and "tms+ams" in methods:
        tms_plans = [t for t, row in rows.items() if row.get("tms") is not None
                     and row["tms"].symbol in ("○", "Δ")]
        four = [t for t in tms_plans if row_symbol(rows[t], "tms+ams") == "○"]
        ratio = (len(four), len(tms_plans))
    reasons: Counter = Counter()
    for r in results:
        if r.symbol == "×":
            reasons[(r.method, r.status, _reason_key(r.reason))] += 1
    return {"counts": counts, "ratio": ratio,
            "reasons": [{"method": m, "status": s, "reason": why, "runs": c}
                        for (m, s, why), c in sorted(reasons.items(),
                                                     key=lambda kv: (-kv[1], kv[0]))]}


def row_symbol(row: dict, method: str) -> str | None:
    cell = row.get(method)
    return None if cell is None else cell.symbol


def _reason_key(reason: str) -> str:
    """A reason with its numbers and pose names folded, to group like failures."""
    text = re.sub(r"goal\d+", "goalN", reason or "(no reason)")
    text = re.sub(r"(?<![A-Za-z_])\d+(\.\d+)?", "#", text)  # not in names (RARM_JOINT0)
    return text[:160]


def format_summary(summary: dict, methods: list[str]) -> str:
    lines = ["random suite, runs per method: " + "; ".join(
        f"{m}: ○ {c['○']}  Δ {c['Δ']}  × {c['×']}" for m, c in summary["counts"].items())]
    if summary["ratio"] is None:
        lines.append("ratio tms+ams ○ / tasks where tms plans (○ or Δ): n/a "
                     "(needs both tms and tms+ams in --methods)")
    else:
        a, b = summary["ratio"]
        pct = f" = {100 * a / b:.0f} %" if b else ""
        lines.append(f"ratio tms+ams ○ / tasks where tms plans (○ or Δ): {a}/{b}{pct}")
    if summary["reasons"]:
        lines.append("× reasons (runs):")
        lines += [f"  {x['runs']:3d}  {x['method']} {x['status']}: {x['reason']}"
                  for x in summary["reasons"]]
    return "\n".join(lines)
