"""The ``tamp-tether`` command line.

Exit codes: 0 success; 1 the input is well-formed but the task is not feasible
(unreachable or colliding pose, no plan); 2 bad input (scenario file, robot
model, gadget); 3 internal error (a bug: rerun with ``--debug``).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from collections.abc import Callable, Sequence

from tamp_tether import __version__
from tamp_tether.errors import BadArgument, TampTetherError
from tamp_tether.forks import default_jobs  # light: the standard library and errors
from tamp_tether.scenario.schema import METHODS as METHOD_NAMES  # light: no planner import

EXIT_OK, EXIT_INFEASIBLE, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
SEED_LIMIT = 2**32  # OMPL's and numpy's seeds: 0 <= seed < 2^32
PROFILE_LINES = 15  # functions `solve --profile` prints
LONGEST_WAITS = 3  # the master's longest waits `solve` prints


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one line and exit 2, like every bad input."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: {message} (see {self.prog} --help)\n")


def _bounded_int(text: str, limit: int | None, expected: str) -> int:
    """An integer 0 <= value (< ``limit``), else argparse's one-line error."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0 or (limit is not None and value >= limit):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text[:40]!r}")
    return value


def _seed(text: str) -> int:
    """``--seed``: an integer 0 <= seed < 2^32."""
    return _bounded_int(text, SEED_LIMIT, "an integer 0 <= seed < 2^32")


def _count(text: str) -> int:
    """An integer >= 0 (``--max-lines``)."""
    return _bounded_int(text, None, "an integer >= 0")


def _check_jobs(jobs: int) -> None:
    """``--jobs``: a positive number of processes."""
    if jobs < 1:
        raise BadArgument("--jobs", "a positive number of processes", str(jobs))


def _check_output_path(option: str, path: str | None, *, folder: bool = False) -> None:
    """Fail at once, before any work, when ``path`` (a file to write, or with
    ``folder`` a folder to write into, made if missing) cannot be written: a folder
    given for a file, a missing folder, one this user may not write. Tries to create
    (and removes) a hidden file there: the only test that works for every cause."""
    import tempfile
    from pathlib import Path

    if path is None:
        return
    p = Path(path)
    try:
        if folder:
            if p.exists() and not p.is_dir():
                raise BadArgument(option, "a folder to write into", f"the file {path}")
            where = p
            while not where.exists() and where != where.parent:  # made when written
                where = where.parent
        else:
            if p.is_dir():
                raise BadArgument(option, "a file to write, not a folder", path)
            where = p.parent
            if not where.is_dir():
                raise BadArgument(option, "a file in an existing folder",
                                  f"{path} (no folder {where})")
            if p.exists() and not os.access(p, os.W_OK):
                raise BadArgument(option, "a file this user may write", f"{path} (read-only)")
        fd, probe = tempfile.mkstemp(dir=where, prefix=".tamp-tether-write-test-")
        os.close(fd)
        os.unlink(probe)
    except (OSError, ValueError) as exc:
        why = getattr(exc, "strerror", None) or str(exc)
        raise BadArgument(option, "a path this user may write", f"{path} ({why})") from None


def _cmd_check(args: argparse.Namespace) -> int:
    from tamp_tether.check import CheckOptions, check_scenario, format_report
    from tamp_tether.scenario import load_scenario
    from tamp_tether.world import build_world

    scenario = load_scenario(args.scenario)
    report = check_scenario(build_world(scenario), CheckOptions(method=args.method))
    print(format_report(report))
    return EXIT_OK if report.ok else EXIT_INFEASIBLE


def _cmd_solve(args: argparse.Namespace) -> int:
    from tamp_tether.deadline import time_cap
    from tamp_tether.job import run_job
    from tamp_tether.scenario import load_scenario
    from tamp_tether.solver import SolveOptions

    _check_output_path("--out", args.out)  # bad output paths: before any planning
    _check_output_path("--out (none given: the current folder)", None if args.out else ".",
                       folder=True)
    _check_output_path("--html", args.html)
    _check_output_path("--profile", args.profile)
    if args.timeout is not None and not 0 < args.timeout < float("inf"):
        raise BadArgument("--timeout", "a positive number of seconds", str(args.timeout))
    _check_jobs(args.jobs)
    profiler = None
    if args.profile:
        import cProfile

        profiler = cProfile.Profile()
        profiler.enable()
    t0 = time.perf_counter()
    try:
        with time_cap(args.timeout):  # from the command's start: loading the world counts
            scenario = load_scenario(args.scenario)
            t_load = time.perf_counter() - t0
            out_path = args.out or f"{scenario.name}.plan.json"
            job = run_job(scenario, out_path,
                          SolveOptions(method=args.method, seed=args.seed, jobs=args.jobs),
                          args.timeout,
                          stage=_stage_printer(sys.stderr))
    finally:
        if profiler is not None:
            profiler.disable()
    code = _report_job(args, scenario, job)
    if profiler is not None:
        _write_profile(profiler, args.profile, t_load, job)
    return code


#: What ``solve`` shows on a terminal while each stage of the job runs.
STAGE_TEXT = {"solve": "planning",
              "timing": "timing the motion", "validate": "re-checking the plan",
              "write": "writing the plan file"}
STAGE_WIDTH = 80


def _stage_printer(stream):
    """``solve``'s stages on one terminal line (cleared when the job ends); None (quiet)
    when ``stream`` is not a terminal."""
    if not stream.isatty():
        return None
    t0 = time.perf_counter()

    def show(stage: str) -> None:
        if stage == "write":  # the last stage, short: clear the line for the report
            stream.write("\r" + " " * STAGE_WIDTH + "\r")
        else:
            took = time.perf_counter() - t0
            line = f"tamp-tether solve: {STAGE_TEXT[stage]}… (after {took:.0f} s)"
            stream.write("\r" + line[:STAGE_WIDTH].ljust(STAGE_WIDTH))
        stream.flush()

    return show


def _report_job(args: argparse.Namespace, scenario, job) -> int:
    """What ``solve`` prints about a finished job, and its exit code."""
    if job.solution is None or job.report is None:  # no plan, or stopped by the cap
        print(f"tamp-tether solve: {job.reason} (status {job.status} written to {job.path})",
              file=sys.stderr)
        return EXIT_INFEASIBLE
    sol, timed, report, out = job.solution, job.timed, job.report, job.path
    assert timed is not None
    t = sol.timings
    print(f"scenario: {scenario.source} (method {sol.method}, seed {sol.seed})")
    print(f"plan: {len(sol.actions)} actions, {sol.n_handovers} handovers, "
          f"{sol.n_regrasps} regrasps on the table, {sol.n_holds} cable holds")
    for i, a in enumerate(sol.actions):
        print(f"  {i:2d} {a.describe()}")
    print("planning time: " + ", ".join(f"{k} {v:.2f} s" for k, v in t.items())
          + f" (total {sum(t.values()):.2f} s; whole job {job.wall_time:.2f} s)")
    extra = timed.duration - timed.master_only
    if sol.assistant is None or sol.assistant.grasp.arm.startswith("master."):  # one robot
        print(f"execution: {timed.duration:.1f} s, {timed.moves} rest-to-rest moves")
    else:
        print(f"execution: {timed.duration:.1f} s with both robots, {timed.master_only:.1f} s "
              f"for the master alone (+{extra:.1f} s waiting for the assistant), "
              f"{timed.moves} rest-to-rest moves")
        print("waits: " + ", ".join(f"{k.replace('_', ' ')} {v:.1f} s"
                                    for k, v in (timed.waits or {}).items()))
        longest = sorted(timed.stops, key=lambda w: (w.start - w.end, w.start))[:LONGEST_WAITS]
        if longest:
            n = len(timed.stops)
            print(f"the master waits {n} time{'s' if n > 1 else ''}"
                  + (f"; the {len(longest)} longest:" if n > len(longest) else ":"))
        for w in longest:
            where = f" at sample {w.sample}" if w.sample is not None else ""
            print(f"  {w.end - w.start:.1f} s from {w.start:.1f} s{where}: {w.why}")
    print(f"cable: {sol.cable.summary()}")
    margins = job.data["metrics"]["clearance_margins"]  # what the plan file says
    classes = [*sol.world.collision.MARGIN_CLASSES, *(["cable"] if sol.assistant else [])]
    kept = ", ".join(f"{c.replace('_', '-')} {margins[c] * 1000:g} mm"
                     + ("" if margins[c] else " (none kept)") for c in classes)
    capped = f"; {len(margins['capped_at_home'])} pairs closer at home kept less" \
        if margins["capped_at_home"] else ""
    print(f"clearance margins: {kept}{capped}")
    if sol.commands:
        moved = sum(c.command.length for c in sol.commands)
        print(f"gadget: {len(sol.commands)} motor commands "
              f"({sum(c.command.kind == 'wind' for c in sol.commands)} wind, "
              f"{sum(c.command.kind == 'unwind' for c in sol.commands)} unwind, "
              f"{moved:.3f} m of cable moved, "
              f"{sum(c.command.duration for c in sol.commands):.1f} s; "
              f"{sum(c.early for c in sol.commands)} before the cable is threshold off, "
              "where a stop costs less)")
    if timed.motor:
        runs = timed.motor
        wound = sum(r.length for r in runs if r.kind == "wind")
        paid = sum(r.length for r in runs if r.kind == "unwind")
        print(f"gadget: the motor runs while the robots move ({len(runs)} runs, {wound:.3f} m "
              f"wound in, {paid:.3f} m paid out, at most {max(r.speed for r in runs):.3f} "
              f"m/s; the cable paid out within {timed.motor_gap * 1000:.1f} mm of the "
              "cable's length at the slider steps)")
    if sol.assistant is not None:
        a = sol.assistant
        who = f"free hand {a.free_arm}: {sol.n_holds} cable holds" if a.free_arm else \
            "the slider hand holds the cable" if sol.slider_holds_cable else "no free hand"
        print(f"slider: in {a.grasp.arm} (grasp {a.grasp.index}, {a.grasps_tried} "
              f"tried), {len(a.steps)} slider steps, {a.reused} reused; {who}; master "
              f"replanned {sol.feedback} times for it")
    if report.ok:
        print(f"validation: no violation ({report.samples} samples re-checked)")
    else:
        print(f"validation: {len(report.violations)} violations; first ones:")
        for line in report.summary(limit=5):
            print("  " + line)
    if job.status == "invalid":
        print(f"status: invalid (the planner claimed success, the re-check above rejects "
              f"the plan); plan written to {out}")
    else:
        print(f"status: {job.status}; plan written to {out}")
    if args.html:
        from tamp_tether.validator import load_plan
        from tamp_tether.viewer.replay import write_replay

        page = write_replay(scenario, load_plan(out), args.html)
        print(f"replay written to {page} (open it in a browser: file://{page.resolve()})")
    # only a validated plan with a clear cable is a success; a Δ plan is written, exit 1
    return EXIT_OK if job.ok else EXIT_INFEASIBLE


def _write_profile(profiler, path: str, t_load: float, job) -> None:
    """``solve --profile``: the job's stages and planning phases, the functions that
    took the most time, and the cProfile dump (for ``python -m pstats`` or snakeviz)."""
    import io
    import pstats

    from tamp_tether.export.atomic import write_atomically

    stages = {"load": t_load, **job.phases}
    print("profile: stages " + ", ".join(f"{k} {v:.2f} s" for k, v in stages.items())
          + f" (total {sum(stages.values()):.2f} s)")
    if job.solution is not None:
        t = job.solution.timings
        print("profile: planning phases " + ", ".join(f"{k} {v:.2f} s" for k, v in t.items()))
    text = io.StringIO()
    pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(PROFILE_LINES)
    rows = [line for line in text.getvalue().splitlines() if line.strip()]
    head = next((i for i, line in enumerate(rows) if line.lstrip().startswith("ncalls")), None)
    if head is not None:
        print(f"profile: the {PROFILE_LINES} functions with the most time of their own:")
        for line in rows[head:head + PROFILE_LINES + 1]:
            print("  " + line)
    out = write_atomically(path, profiler.dump_stats)
    print(f"profile: written to {out} (python -m pstats {out})")


def _cmd_validate(args: argparse.Namespace) -> int:
    from tamp_tether.export.plan_reader import require_plan
    from tamp_tether.validator import load_plan, validate_plan

    plan = require_plan(load_plan(args.plan), args.plan)  # no_plan / timeout: say so, exit 1
    scenario = _plan_scenario(plan, args.scenario, args.plan)
    _check_jobs(args.jobs)
    report = validate_plan(scenario, plan, args.plan, args.clearance, args.certify, args.jobs)
    if report.ok:
        print(f"valid: {report.samples} samples over {report.duration:.1f} s re-checked, "
              "no violation")
    else:
        print(f"INVALID: {len(report.violations)} violations in {report.samples} samples")
        for line in report.summary(limit=args.max_lines):
            print("  " + line)
    if report.clearances is not None:
        print(f"clearance (smallest distance per class of checked pairs, at the same "
              f"samples; measured below {report.clearance_within * 1000:.0f} mm):")
        for cls, c in report.clearances.items():
            past = " (beyond its first 6 cm from the tool)" if cls == "cable" else ""
            print(f"  {cls}: {c.describe(report.clearance_within)}{past}")
        for line in report.below_margin():
            print(f"warning: {line}")
    if report.certified is not None:
        _print_certified(report.certified)
    return EXIT_OK if report.ok else EXIT_INFEASIBLE


def _print_certified(cert) -> None:
    """validate --certify's lines: per class the distance kept at every instant."""
    print(f"certified clearance (kept at every instant between the samples; "
          f"{cert.intervals} intervals, {cert.splits} split):")
    for cls, lb in cert.minimum.items():
        if lb is None:
            print(f"  {cls}: no pair")
            continue
        a, b, t0, t1 = cert.where[cls]
        print(f"  {cls}: ≥ {lb * 1000:.2f} mm, {a} – {b} in t = {t0:.3f}–{t1:.3f} s")
    if cert.uncertified:
        print(f"NOT CERTIFIED: {len(cert.uncertified)} runs of intervals where a contact "
              "between the samples cannot be ruled out:")
        for t0, t1, cls, a, b in cert.uncertified[:20]:
            print(f"  t = {t0:.4f}–{t1:.4f} s  {cls}: {a} – {b}")


def _plan_scenario(plan: dict, scenario_arg: str | None, plan_file: str):
    """The scenario a plan was made for: ``scenario_arg`` (``validate``'s SCENARIO,
    ``view --scenario``) or the file the plan names. Its content must be the one the
    plan records: a plan made for another scenario, or for an earlier version of
    this one, is refused (PlanFileError, exit 2)."""
    from tamp_tether.errors import PlanFileError
    from tamp_tether.scenario import load_scenario

    recorded = plan["scenario"]
    if scenario_arg is None and "file" not in recorded:
        raise PlanFileError(plan_file, "scenario.file", "the scenario file the plan was made "
                            "for (or give --scenario)", "nothing (the key is missing)")
    scenario = load_scenario(scenario_arg or recorded["file"])
    if scenario.content_hash != recorded["content_hash"]:
        if recorded["name"] != scenario.name:
            why = f"a plan made for scenario {recorded['name']!r}, not {scenario.name!r}"
        else:
            why = f"a plan made for an earlier content of {scenario.name!r}"
        raise PlanFileError(plan_file, "scenario.content_hash",
                            f"{scenario.content_hash[:16]}… (the content of {scenario.source})",
                            f"{recorded['content_hash'][:16]}…: {why}")
    return scenario


def _cmd_view(args: argparse.Namespace) -> int:
    from tamp_tether.export.plan_reader import require_plan
    from tamp_tether.validator import load_plan
    from tamp_tether.viewer.replay import write_replay

    _check_output_path("--html", args.html)
    _check_output_path("--png", args.png)
    plan = require_plan(load_plan(args.plan), args.plan)  # no_plan / timeout: say so, exit 1
    scenario = _plan_scenario(plan, args.scenario, args.plan)
    if not args.html and not args.png:
        print("tamp-tether view: nothing to write: give --html FILE and/or --png FILE",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.html:
        out = write_replay(scenario, plan, args.html)
        print(f"replay written to {out} (open it in a browser: file://{out.resolve()})")
    if args.png:
        from tamp_tether.viewer.keyframes import write_keyframes

        print(f"keyframes written to {write_keyframes(scenario, plan, args.png)}")
    if plan["status"] == "invalid":  # drawn all the same, for a look at what is wrong
        print(f"note: {args.plan} has status invalid: the re-check rejected this plan "
              f"(first: {plan['violations'][0]})")
    return EXIT_OK


def _cmd_export(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tamp_tether.export.plan_reader import require_plan
    from tamp_tether.export.rosbag import BAG_PATH, bag_path_ok, write_bag
    from tamp_tether.validator import load_plan

    try:
        import rosbags  # noqa: F401  (write_bag imports it when it writes)
    except ImportError as exc:  # rosbags is an extra
        raise BadArgument("--bag", "the rosbags library (pip install 'tamp-tether[ros]')",
                          f"not installed ({exc.name})") from None
    bag = Path(args.bag)
    if not bag_path_ok(bag):
        raise BadArgument("--bag", BAG_PATH, args.bag)
    # a .mcap file, or a rosbag2 folder (a new one, or an earlier bag's: replaced)
    _check_output_path("--bag", args.bag, folder=bag.suffix != ".mcap")
    plan = require_plan(load_plan(args.plan), args.plan)  # no_plan / timeout: say so, exit 1
    scenario = _plan_scenario(plan, args.scenario, args.plan)
    out = write_bag(scenario, plan, args.bag)
    play = f"ros2 bag play -s mcap {out}" if out.suffix == ".mcap" else f"ros2 bag play {out}"
    print(f"ROS 2 bag (MCAP) written to {out}: open it in Foxglove, or {play}")
    return EXIT_OK


def _cmd_bench(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tamp_tether import bench
    from tamp_tether.scenario.paths import find_scenario, shipped_scenarios

    if args.methods is not None and not args.methods.replace(",", "").strip():
        raise BadArgument("--methods", f"a comma-separated list of methods among "
                          f"{', '.join(METHOD_NAMES)}", repr(args.methods))
    _check_output_path("--out", args.out, folder=True)
    if args.random is not None:
        return _bench_random(args)
    if args.suite is not None or args.goals is not None or args.seed is not None:
        raise BadArgument("--suite/--goals/--seed", "--random N with them", "no --random")
    # shipped scenarios by name from any folder (the runs get absolute paths)
    scenarios = [str(find_scenario(s)) for s in args.scenarios] or [
        str(shipped_scenarios() / "balancer" / f"task_{t}.yaml")
        for t in ("i", "ii", "iii", "iv", "v")]
    out = Path(args.out)
    results, rows, methods = _run_bench(args, scenarios)
    bench.write_outputs(out, results, rows, methods, bench.meta_info(args.timeout, args.runs))
    print(bench.format_table(rows, methods))
    for r in results:
        if r.symbol == "×" and r.reason:
            print(f"  {r.task} {r.method} seed {r.seed}: {r.status}: {r.reason[:300]}")
    print(f"results: {out / 'bench.json'}, {out / 'bench.csv'}, {out / 'ompl'}/*.log "
          f"(OMPL benchmark logs), plans in {out / 'plans'}")
    return EXIT_OK


def _run_bench(args: argparse.Namespace, scenarios: list[str]):
    """Run the bench on ``scenarios`` as ``args`` say: (runs, Table I rows, methods)."""
    from pathlib import Path

    from tamp_tether import bench

    ids = bench.task_ids(scenarios)
    goals = {ids[str(Path(s).resolve())]: bench.goals_of(s) for s in scenarios}  # bad input: no run
    methods = _bench_methods(args)
    results = bench.run_all(scenarios, methods, args.runs, args.jobs, Path(args.out),
                            args.timeout, bench.progress_printer(), args.scheduler,
                            args.resume)
    return results, bench.table(results, methods, goals), methods


def _bench_methods(args: argparse.Namespace) -> list[str]:
    methods = [m.strip() for m in (args.methods or ",".join(METHOD_NAMES)).split(",")
               if m.strip()]
    for m in methods:
        if m not in METHOD_NAMES:
            raise BadArgument("--methods", f"methods among {', '.join(METHOD_NAMES)}", m)
    if args.runs < 1 or args.jobs < 1 or args.timeout <= 0:
        raise BadArgument("--runs/--jobs/--timeout", "positive numbers",
                          f"{args.runs}/{args.jobs}/{args.timeout}")
    return methods


def _bench_random(args: argparse.Namespace) -> int:
    """``bench --random N``: draw the tasks into OUT/tasks, bench them, report."""
    from pathlib import Path

    from tamp_tether import bench, suite

    if args.scenarios:
        raise BadArgument("--random", "no scenario files with --random",
                          " ".join(args.scenarios)[:80])
    if args.random < 1 or (args.goals is not None and args.goals < 1):
        raise BadArgument("--random/--goals", "integers >= 1", f"{args.random}/{args.goals}")
    spec = suite.load_suite(args.suite)  # a bad suite file: exit 2 before any work
    _bench_methods(args)  # bad methods, runs, jobs: exit 2 before the draw
    out = Path(args.out)
    goals = args.goals or 3
    seed = args.seed if args.seed is not None else 0
    print(f"drawing {args.random} tasks of {goals} goals (seed {seed}) into {out / 'tasks'}",
          file=sys.stderr)
    scenarios = [str(p.resolve()) for p in suite.draw_tasks(args.random, seed, goals,
                                                              out / "tasks", spec)]
    results, rows, methods = _run_bench(args, scenarios)
    summary = suite.summarize(results, rows, methods)
    meta = {**bench.meta_info(args.timeout, args.runs),
            "random": {"tasks": args.random, "seed": seed, "goals": goals,
                       "suite": str(Path(args.suite).resolve()) if args.suite else None,
                       "base": str(spec.base), "ratio": summary["ratio"],
                       "counts": summary["counts"], "reasons": summary["reasons"]}}
    bench.write_outputs(out, results, rows, methods, meta)
    print(bench.format_table(rows, methods))
    print(suite.format_summary(summary, methods))
    print(f"results: {out / 'bench.json'}, {out / 'bench.csv'}, {out / 'ompl'}/*.log "
          f"(OMPL benchmark logs), tasks in {out / 'tasks'}, plans in {out / 'plans'}")
    return EXIT_OK


def _cmd_gadgets(args: argparse.Namespace) -> int:
    from tamp_tether.gadgets import installed_gadgets

    found = installed_gadgets()
    if not found:
        print("no gadget plugins installed (pip install plugins/balancer)")
    for name, dist in found.items():
        print(f"{name}: {dist}")
    return EXIT_OK


def _cmd_schema(args: argparse.Namespace) -> int:
    from tamp_tether.scenario.convert import json_schema
    from tamp_tether.scenario.schema import Scenario

    if args.plan:
        from tamp_tether.export.plan_schema import PLAN_SCHEMA

        print(json.dumps(PLAN_SCHEMA, indent=2))
        return EXIT_OK

    schema = json_schema(Scenario)
    schema["title"] = "tamp-tether scenario (schema_version 1)"
    print(json.dumps(schema, indent=2))
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="tamp-tether",
        description="Task and motion planning for tethered tools with two dual-arm robots.")
    p.add_argument("--version", action="version", version=f"tamp-tether {__version__}")
    p.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    p.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    c = sub.add_parser("check", help="which master hand can grasp the tool at each task pose")
    c.add_argument("scenario", help="scenario YAML file")
    c.add_argument("--method", choices=list(METHOD_NAMES),
                   help="check what this method's planner sees: its grasps and node tests "
                   "(default: the scenario's planner.method, as solve)")
    c.set_defaults(func=_cmd_check)

    v = sub.add_parser("solve", help="plan a scenario and write the plan file")
    v.add_argument("scenario", help="scenario YAML file")
    v.add_argument("--method", choices=list(METHOD_NAMES),
                   help="planning method (default: the scenario's planner.method)")
    v.add_argument("--seed", type=_seed, help="random seed, 0 <= seed < 2^32 (default: the "
                   "scenario's)")
    v.add_argument("--out", help="plan file to write (default: <scenario name>.plan.json)")
    v.add_argument("--html", help="also write the replay page (one HTML file)")
    v.add_argument("--profile", metavar="FILE",
                   help="profile the job: print its stages' and planning phases' times and "
                   "the functions that took the most time, and write the cProfile dump "
                   "to FILE (the plan is the same as without it)")
    v.add_argument("--timeout", type=float, default=None,
                   help="wall-clock safety cap of the whole job [s] (default: the "
                   "scenario's planner.time_limit); a run it stops is written with "
                   "status timeout, exit 1")
    v.add_argument("--jobs", type=int, default=default_jobs(),
                   help="processes that share the planning work (Alg. 1's slider grasps) "
                   "and the validator's checks; the plan is the same for any number "
                   "(default: the cores)")
    v.set_defaults(func=_cmd_solve)

    b = sub.add_parser("bench", help="the paper's benchmark: methods x tasks x runs, "
                       "Table I (and JSON, CSV, OMPL benchmark logs)")
    b.add_argument("scenarios", nargs="*",
                   help="scenario files (default: scenarios/balancer/task_i..v.yaml)")
    b.add_argument("--methods", default=None,
                   help="comma-separated methods (default: every implemented one)")
    b.add_argument("--runs", type=int, default=5, help="runs per method and task (seeds 0..N-1)")
    b.add_argument("--jobs", type=int, default=default_jobs(),
                   help="runs in parallel (default: the number of cores)")
    b.add_argument("--timeout", type=float, default=900.0,
                   help="a run still going after this many seconds is killed and "
                   "recorded as a time-out (default 900)")
    b.add_argument("--out", default="bench", help="output directory (default: ./bench)")
    b.add_argument("--random", type=int, default=None, metavar="N",
                   help="bench N random tasks instead of scenario files (written to "
                   "OUT/tasks; docs/benchmark.md)")
    b.add_argument("--seed", type=_seed, default=None,
                   help="with --random: the seed of the task draw (default 0)")
    b.add_argument("--goals", type=int, default=None, metavar="K",
                   help="with --random: goals per task (default 3)")
    b.add_argument("--suite", default=None, metavar="FILE",
                   help="with --random: a suite file (base workcell, obstacles, tool "
                   "variants, anchors)")
    b.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="run on this Dask cluster instead of this machine (--jobs is then "
                   "the cluster's; docs/cluster.md)")
    b.add_argument("--resume", action="store_true",
                   help="take the runs whose record (OUT/runs) and plan file exist from "
                   "there instead of running them again")
    b.set_defaults(func=_cmd_bench)

    gd = sub.add_parser("gadgets", help="list the installed gadget plugins")
    gd.set_defaults(func=_cmd_gadgets)

    s = sub.add_parser("view", help="write a replay of a plan file (one HTML file)")
    s.add_argument("plan", help="the plan file (JSON)")
    s.add_argument("--html", help="the replay page to write")
    s.add_argument("--png", help="a keyframe strip to write (one picture per action)")
    s.add_argument("--scenario", help="the scenario (default: the file the plan names)")
    s.set_defaults(func=_cmd_view)
    s = sub.add_parser("export", help="write a plan file as a ROS 2 bag (MCAP): joint "
                       "trajectories, joint states, tf, markers, robot description")
    s.add_argument("plan", help="the plan file (JSON)")
    s.add_argument("--bag", required=True, help="the .mcap file to write (another name: a "
                   "rosbag2 folder with metadata.yaml)")
    s.add_argument("--scenario", help="the scenario (default: the file the plan names)")
    s.set_defaults(func=_cmd_export)
    s = sub.add_parser("validate", help="re-check a plan file with the world model only")
    s.add_argument("scenario", help="the scenario the plan was made for")
    s.add_argument("plan", help="the plan file (JSON)")
    s.add_argument("--max-lines", type=_count, default=50,
                   help="violation runs to print (default 50)")
    s.add_argument("--clearance", action="store_true",
                   help="also print the smallest distance per class of pairs (robot-robot, "
                   "a robot's own links, robot-environment, tool or slider, cable), with "
                   "the pair and the time (about doubles the time)")
    s.add_argument("--certify", action="store_true",
                   help="also bound the smallest distance per class over every instant "
                   "between the samples, from how far each body can move (about "
                   "twice the time)")
    s.add_argument("--jobs", type=int, default=default_jobs(),
                   help="processes that share the checks (runs of consecutive instants; "
                   "one with --certify); the report is the same for any number (default: "
                   "the cores)")
    s.set_defaults(func=_cmd_validate)
    s = sub.add_parser("schema", help="print the JSON Schema of the scenario format "
                       "(--plan: of the plan file)")
    s.add_argument("--plan", action="store_true", help="the plan file's schema instead")
    s.set_defaults(func=_cmd_schema)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except TampTetherError as exc:
        print(f"tamp-tether {args.command}: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"tamp-tether {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (`... | head`): not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except Exception as exc:  # a bug: say so in one line unless asked for the traceback
        if args.debug:
            raise
        print(f"tamp-tether {args.command}: internal error (a bug): {type(exc).__name__}: "
              f"{exc} (rerun with --debug for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
