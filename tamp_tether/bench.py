"""The paper's benchmark (Table I): every method on every task, N runs each.

Each run is its own process (a run that hangs is killed at the time-out and
recorded as such), seeded with run index r (seeds 0 .. N-1), and does what
`tamp-tether solve` does (:func:`tamp_tether.job.run_job`): plan, time,
validate, write the plan file. The plan does not depend on the process it runs
in, the load of the machine or the number of parallel jobs. A run counts as

- ○ ``success``: a plan that keeps the cable clear and passes the validator;
- Δ ``cable_collision``: a plan whose cable collides or that places the tool
  while the cable pulls on it (the TMS baseline's verdict), or a "success" the
  validator rejects for the cable only;
- × anything else: ``no_plan`` (with the planner's reason), ``invalid`` (a
  claimed success the validator rejects), ``timeout``, ``crash``.

The planning time of a run is the sum of its planning phases [s] (building the
world included, timing and validation not); a cell's time is the mean over
its runs that produced a plan (○ or Δ), as in the paper. Runs are timed cold: the
regrasp graph's node verdicts are computed, not read from the disk cache a solve
before may have left (:mod:`tamp_tether.task.node_cache`; the plans are the same).

Outputs in ``--out``: ``bench.json`` (every run, the table), ``bench.csv`` (one
row per run), ``ompl/<task>.log`` (OMPL's benchmark log format: the task is the
experiment, each method a planner; ``ompl_benchmark_statistics.py`` from the
``ompl`` wheel turns them into a Planner Arena database) and ``plans/`` (every
plan file).
"""

from __future__ import annotations

import csv
import io
import json
import math
import multiprocessing as mp
import os
import platform
import socket
import sys
import time
import traceback
from dataclasses import asdict, dataclass, field
from datetime import datetime
from pathlib import Path

from tamp_tether.export.atomic import write_atomically

SYMBOL = {"success": "○", "cable_collision": "Δ"}
STATUSES = ("success", "cable_collision", "no_plan", "invalid", "timeout", "crash")


@dataclass
class Run:
    """One run of one method on one task."""

    task: str
    scenario: str
    method: str
    seed: int
    status: str = "crash"
    reason: str = ""
    planning_time: float | None = None
    wall_time: float = 0.0
    handovers: int | None = None
    regrasps: int | None = None
    holds: int | None = None
    min_clearance: float | None = None
    violations: int | None = None
    plan_file: str | None = None

    @property
    def symbol(self) -> str:
        return SYMBOL.get(self.status, "×")


@dataclass
class Cell:
    symbol: str
    count: str  # e.g. "5/5": runs with that symbol
    mean_time: float | None
    statuses: dict[str, int] = field(default_factory=dict)

    def text(self) -> str:
        t = "-" if self.mean_time is None else f"{self.mean_time:.2f}"
        n, total = self.count.split("/")
        return f"{self.symbol} [{t}]" + ("" if n == total else f" ({self.count})")


def task_id(scenario: str) -> str:
    """``task_iv.yaml`` -> ``iv``; other names as they are."""
    stem = Path(scenario).stem
    return stem[5:] if stem.startswith("task_") else stem


def task_ids(scenarios: list[str]) -> dict[str, str]:
    """Each scenario file's task name in the table and in the output files' names:
    :func:`task_id`, qualified by as many of its folders as it takes to tell apart
    files of one name in different folders (``balancer/i``, ``mid_spot/i``); keys are
    the resolved paths."""
    paths = list(dict.fromkeys(str(Path(s).resolve()) for s in scenarios))
    depth = dict.fromkeys(paths, 0)

    def label(p: str) -> str:
        parts = Path(p).parent.parts[len(Path(p).parent.parts) - depth[p]:] if depth[p] else ()
        return "/".join((*parts, task_id(p)))

    while True:
        seen: dict[str, list[str]] = {}
        for p in paths:
            seen.setdefault(label(p), []).append(p)
        clash = [p for ps in seen.values() if len(ps) > 1 for p in ps]
        if not clash:
            return {p: label(p) for p in paths}
        for p in clash:
            depth[p] += 1


def _file_stem(task: str) -> str:
    """A task name as part of a file name (``mid_spot/i`` -> ``mid_spot-i``)."""
    return task.replace("/", "-")


def _record(scenario: str, method: str, seed: int, plan_path: str) -> dict:
    """The job `tamp-tether solve` runs (plan, time, validate, write the plan file at
    ``plan_path``), as the fields of its :class:`Run`; a crash is a result too."""
    out: dict = {}
    try:
        from tamp_tether.job import run_job
        from tamp_tether.scenario import load_scenario
        from tamp_tether.solver import SolveOptions
        from tamp_tether.task.tms import TMSOptions

        sc = load_scenario(scenario)
        # timed cold: the node verdicts computed, not read from an earlier run's cache
        job = run_job(sc, plan_path, SolveOptions(method=method, seed=seed,
                                                  tms=TMSOptions(node_cache=False)))
        out.update(status=job.status, reason=job.reason, plan_file=str(job.path))
        sol, report = job.solution, job.report
        if sol is not None and report is not None:
            out.update(planning_time=job.planning_time, handovers=sol.n_handovers,
                       regrasps=sol.n_regrasps, holds=sol.n_holds,
                       min_clearance=sol.cable.min_clearance
                       if math.isfinite(sol.cable.min_clearance) else None,
                       violations=len(report.violations))
            if job.status == "invalid" and all("cable" in f"{v.what} {v.detail}"
                                               for v in report.violations):
                out["status"] = "cable_collision"  # a claimed success, rejected for the cable
    except BaseException as exc:  # a crash of the run is a result, not the bench's end
        out = {"status": "crash", "reason": f"{type(exc).__name__}: {exc}",
               "traceback": traceback.format_exc(), **out}
    return out


def _worker(scenario: str, method: str, seed: int, plan_path: str, conn) -> None:
    """Runs in the child process: :func:`_record`, sent back through ``conn``."""
    try:
        conn.send(_record(scenario, method, seed, plan_path))
    finally:
        conn.close()


def plan_name(r: Run) -> str:
    """The run's plan file name in ``OUT/plans`` (and its record's in ``OUT/runs``)."""
    return f"{_file_stem(r.task)}_{r.method}_{r.seed}"


def _save_record(out: Path, r: Run) -> None:
    """``OUT/runs/<name>.json``: the finished run (what ``--resume`` reads back)."""
    _write_text(out / "runs" / f"{plan_name(r)}.json", json.dumps(asdict(r), indent=1))


def _load_record(out: Path, r: Run) -> bool:
    """Fill ``r`` from its record in ``OUT/runs`` if one was written and its plan file
    is there; True if so. A run that crashed or timed out is run again (a lost
    worker, a busier machine, another ``--timeout``)."""
    f = out / "runs" / f"{plan_name(r)}.json"
    if not f.is_file():
        return False
    try:
        rec = json.loads(f.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    if (rec.get("scenario"), rec.get("method"), rec.get("seed")) != (r.scenario, r.method,
                                                                      r.seed):
        return False
    if rec.get("status") in ("timeout", "crash"):  # the machine's trouble, maybe: again
        return False
    plan = rec.get("plan_file")
    if not (plan and Path(plan).is_file()):
        return False
    for k, v in rec.items():
        if hasattr(r, k):
            setattr(r, k, v)
    return True


def run_all(scenarios: list[str], methods: list[str], runs: int, jobs: int, out: Path,
            timeout: float, progress=None, scheduler: str | None = None,
            resume: bool = False) -> list[Run]:
    """Every (scenario, method, seed): ``jobs`` processes at a time on this machine, or
    on the Dask cluster at ``scheduler`` (``tcp://HOST:PORT``; :mod:`tamp_tether.cluster`).
    Each finished run's record is written to ``OUT/runs``; ``resume``: the runs whose
    record (and plan file) is already there are taken from it, not run again."""
    (out / "plans").mkdir(parents=True, exist_ok=True)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    ids = task_ids(scenarios)
    todo = [Run(ids[p], p, m, seed) for p in (str(Path(s).resolve()) for s in scenarios)
            for m in methods for seed in range(runs)]
    done = [0]

    def finished(r: Run) -> None:
        _save_record(out, r)
        done[0] += 1
        if progress is not None:
            progress(done[0], len(todo), r)

    pending = []
    for i, r in enumerate(todo):
        if resume and _load_record(out, r):
            done[0] += 1
            if progress is not None:
                progress(done[0], len(todo), r, resumed=True)
        else:
            pending.append(i)
    if scheduler is not None:
        from tamp_tether.cluster import run_on_cluster

        run_on_cluster([todo[i] for i in pending], out, timeout, scheduler, finished)
    else:
        _run_here(todo, pending, jobs, out, timeout, finished)
    return todo


def _run_here(todo: list[Run], pending: list[int], jobs: int, out: Path, timeout: float,
              finished) -> None:
    """The runs ``pending`` (indices into ``todo``), ``jobs`` processes at a time."""
    ctx = mp.get_context("spawn")
    running: dict[int, tuple] = {}
    while pending or running:
        while pending and len(running) < jobs:
            i = pending.pop(0)
            r = todo[i]
            plan = out / "plans" / f"{plan_name(r)}.plan.json"
            rx, tx = ctx.Pipe(duplex=False)
            p = ctx.Process(target=_worker, args=(r.scenario, r.method, r.seed, str(plan), tx),
                            daemon=True)
            p.start()
            tx.close()
            running[i] = (p, rx, time.monotonic())
        time.sleep(0.05)
        for i, (p, rx, t0) in list(running.items()):
            r = todo[i]
            msg = None
            if rx.poll():
                try:
                    msg = rx.recv()
                except EOFError:
                    msg = {"status": "crash", "reason": f"the run's process died "
                                                        f"(exit {p.exitcode})"}
            elif not p.is_alive():
                msg = {"status": "crash", "reason": f"the run's process died (exit {p.exitcode})"}
            elif time.monotonic() - t0 > timeout:
                p.kill()
                msg = {"status": "timeout", "reason": f"no result within {timeout:g} s"}
            if msg is None:
                continue
            p.join(5)
            rx.close()
            r.wall_time = time.monotonic() - t0
            for k, v in msg.items():
                if hasattr(r, k):
                    setattr(r, k, v)
            del running[i]
            finished(r)


def table(results: list[Run], methods: list[str], goals: dict[str, str]) -> dict:
    """{task: {"goals": ..., method: Cell}} in the order the tasks came."""
    rows: dict[str, dict] = {}
    for r in results:
        rows.setdefault(r.task, {"goals": goals.get(r.task, "")})
    for task, row in rows.items():
        for m in methods:
            rs = [r for r in results if r.task == task and r.method == m]
            if not rs:
                continue
            symbols = [r.symbol for r in rs]
            best = max(("○", "Δ", "×"), key=lambda s: (symbols.count(s), s == "○", s == "Δ"))
            planned = [r.planning_time for r in rs if r.symbol != "×"
                       and r.planning_time is not None]
            statuses = {s: sum(r.status == s for r in rs) for s in STATUSES
                        if any(r.status == s for r in rs)}
            row[m] = Cell(best, f"{symbols.count(best)}/{len(rs)}",
                          sum(planned) / len(planned) if planned else None, statuses)
    return rows


def format_table(rows: dict, methods: list[str]) -> str:
    heads = ["Task ID", "Goals", *(m.upper() for m in methods)]
    body = [[t, row["goals"], *(row[m].text() if m in row else "" for m in methods)]
            for t, row in rows.items()]
    widths = [max(len(x) for x in col) for col in zip(heads, *body, strict=True)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(heads, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) for row in body]
    lines.append("○ success  Δ planned, cable collides or tool placed under tension  × no plan; "
                 "[mean planning time of the runs with a plan, s]; (k/N) when the runs differ")
    return "\n".join(lines)


def goals_of(scenario: str) -> str:
    """The goal list as the paper writes it: ``1, 4, 3`` for goal1, goal4, goal3."""
    from tamp_tether.scenario import load_scenario

    names = load_scenario(scenario).task.goals
    return ", ".join(n[4:] if n.startswith("goal") and n[4:].isdigit() else n for n in names)


def _write_text(path: Path, text: str) -> None:
    write_atomically(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def write_outputs(out: Path, results: list[Run], rows: dict, methods: list[str], meta: dict
                  ) -> None:
    doc = {"format": "tamp-tether-bench/1", **meta, "methods": methods,
           "table": {t: {k: (asdict(v) if isinstance(v, Cell) else v) for k, v in row.items()}
                     for t, row in rows.items()},
           "runs": [{**asdict(r), "symbol": r.symbol} for r in results]}
    _write_text(out / "bench.json", json.dumps(doc, indent=1, ensure_ascii=False))
    buf = io.StringIO()
    cols = [*Run.__dataclass_fields__, "symbol"]
    w = csv.DictWriter(buf, fieldnames=cols)
    w.writeheader()
    for r in results:
        w.writerow({**asdict(r), "symbol": r.symbol})
    _write_text(out / "bench.csv", buf.getvalue())
    (out / "ompl").mkdir(exist_ok=True)
    for task in rows:
        _write_text(out / "ompl" / f"{_file_stem(task)}.log",
                    ompl_log(task, [r for r in results if r.task == task], methods, meta))


def ompl_log(task: str, results: list[Run], methods: list[str], meta: dict) -> str:
    """One experiment (the task) in OMPL's benchmark log format, one planner per method."""
    runs = max((sum(r.method == m for r in results) for m in methods), default=0)
    lines = [f"tamp-tether version {meta['version']}",
             f"Experiment task_{task}",
             "0 experiment properties",
             f"Running on {meta['hostname']}",
             f"Starting at {meta['date']}",
             "<<<|", f"scenario {results[0].scenario if results else ''}", "|>>>",
             "<<<|", meta["cpu"], "|>>>",
             "0 is the random seed",
             f"{meta['timeout']:g} seconds per run",
             "0 MB per run",
             f"{runs} runs per planner",
             f"{sum(r.wall_time for r in results):.3f} seconds spent to collect the data",
             "1 enum types",
             "status|" + "|".join(STATUSES),
             f"{len(methods)} planners"]
    props = [("time", "REAL"), ("solved", "BOOLEAN"), ("cable_clear", "BOOLEAN"),
             ("status", "ENUM"), ("seed", "INTEGER"), ("handovers", "INTEGER"),
             ("regrasps", "INTEGER"), ("holds", "INTEGER"), ("min_clearance", "REAL")]
    for m in methods:
        rs = [r for r in results if r.method == m]
        lines += [m, "0 common properties", f"{len(props)} properties for each run"]
        lines += [f"{n} {t}" for n, t in props]
        lines.append(f"{len(rs)} runs")
        for r in rs:
            vals = [r.planning_time if r.planning_time is not None else r.wall_time,
                    int(r.symbol != "×"), int(r.symbol == "○"), STATUSES.index(r.status),
                    r.seed, r.handovers, r.regrasps, r.holds, r.min_clearance]
            lines.append("".join(f"{'' if v is None else v}; " for v in vals))
        lines.append(".")
    return "\n".join(lines) + "\n"


def meta_info(timeout: float, runs: int) -> dict:
    from importlib.metadata import version

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"version": version("tamp-tether"), "hostname": socket.gethostname(),
            "date": datetime.now().strftime("%Y-%m-%d %H:%M:%S"),
            "cpu": f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}",
            "timeout": timeout, "runs": runs}


def progress_printer(stream=sys.stderr, clock=time.monotonic):
    """A progress bar on a terminal, one line per finished run otherwise; both with
    the expected time left (the mean wall time of the runs finished so far, times
    the runs left, shared among the parallel jobs as they went)."""
    tty = stream.isatty()
    t0 = clock()
    taken = [0]  # runs taken from their records (--resume): no time spent on them

    def left(done: int, total: int) -> str:
        ran = done - taken[0]
        if ran <= 0 or done >= total:
            return ""
        rest = (clock() - t0) / ran * (total - done)
        return f", about {_duration(rest)} left"

    def show(done: int, total: int, r: Run, resumed: bool = False) -> None:
        what = f"{r.task} {r.method} seed {r.seed}: {r.symbol} {r.status}"
        if resumed:
            taken[0] += 1
            what += " (from its record)"
        eta = left(done, total)
        if tty:
            n = 30 * done // total
            stream.write(f"\r[{'#' * n}{'.' * (30 - n)}] {done}/{total}{eta} "
                         f"{what[:50]:50}")
            if done == total:
                stream.write("\n")
        else:
            stream.write(f"bench {done}/{total}: {what} ({r.wall_time:.1f} s{eta})\n")
        stream.flush()

    return show


def _duration(s: float) -> str:
    """``42 s``, ``7 min``, ``2 h 05 min``."""
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.0f} min"
    return f"{int(s // 3600)} h {int(s % 3600 // 60):02d} min"
