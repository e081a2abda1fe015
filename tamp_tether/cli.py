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

EXIT_OK, EXIT_INFEASIBLE, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


def _cmd_check(args: argparse.Namespace) -> int:
    from tamp_tether.check import check_scenario, format_report
    from tamp_tether.scenario import load_scenario
    from tamp_tether.world import build_world

    scenario = load_scenario(args.scenario)
    report = check_scenario(build_world(scenario))
    print(format_report(report))
    return EXIT_OK if report.ok else EXIT_INFEASIBLE


def _cmd_solve(args: argparse.Namespace) -> int:
    from tamp_tether.errors import PlanningFailed
    from tamp_tether.export.planfile import no_plan_dict, write_json, write_plan
    from tamp_tether.scenario import load_scenario
    from tamp_tether.solve import SolveOptions, solve
    from tamp_tether.timing.schedule import time_plan
    from tamp_tether.validate import load_plan, validate_plan

    scenario = load_scenario(args.scenario)
    out_path = args.out or f"{scenario.name}.plan.json"
    t0 = time.perf_counter()
    try:
        sol = solve(scenario, SolveOptions(method=args.method, seed=args.seed))
    except PlanningFailed as exc:
        method = args.method or scenario.planner.method
        seed = scenario.planner.seed if args.seed is None else args.seed
        written = write_json(no_plan_dict(scenario, method, seed, str(exc),
                                          time.perf_counter() - t0), out_path)
        print(f"tamp-tether solve: {exc} (status no_plan written to {written})",
              file=sys.stderr)
        return EXIT_INFEASIBLE
    timed = time_plan(sol)
    out = write_plan(sol, out_path, timed)
    report = validate_plan(scenario, load_plan(out), str(out))
    t = sol.timings
    print(f"scenario: {scenario.source} (method {sol.method}, seed {sol.seed})")
    print(f"plan: {len(sol.actions)} actions, {sol.n_handovers} handovers, "
          f"{sol.n_regrasps} regrasps on the table, {sol.n_holds} cable holds")
    for i, a in enumerate(sol.actions):
        print(f"  {i:2d} {a.describe()}")
    print("planning time: " + ", ".join(f"{k} {v:.2f} s" for k, v in t.items())
          + f" (total {sum(t.values()):.2f} s)")
    extra = timed.duration - timed.master_only
    if sol.assistant is None or sol.assistant.grasp.arm.startswith("master."):  # one robot
        print(f"execution: {timed.duration:.1f} s, {timed.moves} rest-to-rest moves")
    else:
        print(f"execution: {timed.duration:.1f} s with both robots, {timed.master_only:.1f} s "
              f"for the master alone (+{extra:.1f} s waiting for the assistant), "
              f"{timed.moves} rest-to-rest moves")
    print(f"cable: {sol.cable.summary()}")
    if sol.commands:
        moved = sum(c.command.length for c in sol.commands)
        print(f"gadget: {len(sol.commands)} motor commands "
              f"({sum(c.command.kind == 'wind' for c in sol.commands)} wind, "
              f"{sum(c.command.kind == 'unwind' for c in sol.commands)} unwind, "
              f"{moved:.3f} m of cable moved, "
              f"{sum(c.command.duration for c in sol.commands):.1f} s)")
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
    if sol.status == "success" and not report.ok:
        print(f"status: invalid (the planner claimed success, the re-check above rejects "
              f"the plan); plan written to {out}")
    else:
        print(f"status: {sol.status}; plan written to {out}")
    if args.html:
        from tamp_tether.viewer.replay import write_replay

        page = write_replay(scenario, load_plan(out), args.html)
        print(f"replay written to {page} (open it in a browser: file://{page.resolve()})")
    # a plan that claims success but fails the independent re-check is not one
    return EXIT_INFEASIBLE if sol.status == "success" and not report.ok else EXIT_OK


def _cmd_validate(args: argparse.Namespace) -> int:
    from tamp_tether.scenario import load_scenario
    from tamp_tether.validate import load_plan, validate_plan

    scenario = load_scenario(args.scenario)
    report = validate_plan(scenario, load_plan(args.plan), args.plan)
    if report.ok:
        print(f"valid: {report.samples} samples over {report.duration:.1f} s re-checked, "
              "no violation")
        return EXIT_OK
    print(f"INVALID: {len(report.violations)} violations in {report.samples} samples")
    for line in report.summary(limit=args.max_lines):
        print("  " + line)
    return EXIT_INFEASIBLE


def _plan_scenario(plan: dict, scenario_arg: str | None, plan_file: str):
    """The scenario a plan was made for: ``--scenario`` or the file the plan names;
    its content must be the one the plan records."""
    from tamp_tether.errors import ScenarioError
    from tamp_tether.scenario import load_scenario

    scenario = load_scenario(scenario_arg or plan["scenario"]["file"])
    if scenario.content_hash != plan["scenario"]["content_hash"]:
        raise ScenarioError(plan_file, "scenario.content_hash",
                            f"the content of {scenario.source} when the plan was made",
                            "a scenario that has changed since")
    return scenario


def _cmd_view(args: argparse.Namespace) -> int:
    from tamp_tether.validate import load_plan
    from tamp_tether.viewer.replay import write_replay

    plan = load_plan(args.plan)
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
    return EXIT_OK


def _cmd_bench(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tamp_tether import bench
    from tamp_tether.solve import IMPLEMENTED_METHODS

    scenarios = args.scenarios or [f"scenarios/balancer/task_{t}.yaml"
                                   for t in ("i", "ii", "iii", "iv", "v")]
    goals = {}
    for s in scenarios:  # bad input stops the bench before any run
        goals[bench.task_id(s)] = bench.goals_of(s)
    methods = [m.strip() for m in (args.methods or ",".join(IMPLEMENTED_METHODS)).split(",")
               if m.strip()]
    for m in methods:
        if m not in IMPLEMENTED_METHODS:
            raise BadArgument("--methods", f"methods among {', '.join(IMPLEMENTED_METHODS)}",
                              m)
    if args.runs < 1 or args.jobs < 1 or args.timeout <= 0:
        raise BadArgument("--runs/--jobs/--timeout", "positive numbers",
                          f"{args.runs}/{args.jobs}/{args.timeout}")
    out = Path(args.out)
    results = bench.run_all(scenarios, methods, args.runs, args.jobs, out, args.timeout,
                            bench.progress_printer())
    rows = bench.table(results, methods, goals)
    bench.write_outputs(out, results, rows, methods, bench.meta_info(args.timeout, args.runs))
    print(bench.format_table(rows, methods))
    for r in results:
        if r.symbol == "×" and r.reason:
            print(f"  {r.task} {r.method} seed {r.seed}: {r.status}: {r.reason[:300]}")
    print(f"results: {out / 'bench.json'}, {out / 'bench.csv'}, {out / 'ompl'}/*.log "
          f"(OMPL benchmark logs), plans in {out / 'plans'}")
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
    p = argparse.ArgumentParser(
        prog="tamp-tether",
        description="Task and motion planning for tethered tools with two dual-arm robots.")
    p.add_argument("--version", action="version", version=f"tamp-tether {__version__}")
    p.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    p.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    c = sub.add_parser("check", help="which master hand can grasp the tool at each task pose")
    c.add_argument("scenario", help="scenario YAML file")
    c.set_defaults(func=_cmd_check)

    v = sub.add_parser("solve", help="plan a scenario and write the plan file")
    v.add_argument("scenario", help="scenario YAML file")
    v.add_argument("--method", choices=["tms+ams", "tms", "cms", "csh"],
                   help="planning method (default: the scenario's planner.method)")
    v.add_argument("--seed", type=int, help="random seed (default: the scenario's)")
    v.add_argument("--out", help="plan file to write (default: <scenario name>.plan.json)")
    v.add_argument("--html", help="also write the replay page (one HTML file)")
    v.set_defaults(func=_cmd_solve)

    b = sub.add_parser("bench", help="the paper's benchmark: methods x tasks x runs, "
                       "Table I (and JSON, CSV, OMPL benchmark logs)")
    b.add_argument("scenarios", nargs="*",
                   help="scenario files (default: scenarios/balancer/task_i..v.yaml)")
    b.add_argument("--methods", default=None,
                   help="comma-separated methods (default: every implemented one)")
    b.add_argument("--runs", type=int, default=5, help="runs per method and task (seeds 0..N-1)")
    b.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help="runs in parallel (default: the number of cores)")
    b.add_argument("--timeout", type=float, default=900.0,
                   help="a run still going after this many seconds is killed and "
                   "recorded as a time-out (default 900)")
    b.add_argument("--out", default="bench", help="output directory (default: ./bench)")
    b.set_defaults(func=_cmd_bench)

    gd = sub.add_parser("gadgets", help="list the installed gadget plugins")
    gd.set_defaults(func=_cmd_gadgets)

    s = sub.add_parser("view", help="write a replay of a plan file (one HTML file)")
    s.add_argument("plan", help="the plan file (JSON)")
    s.add_argument("--html", help="the replay page to write")
    s.add_argument("--png", help="a keyframe strip to write (one picture per action)")
    s.add_argument("--scenario", help="the scenario (default: the file the plan names)")
    s.set_defaults(func=_cmd_view)
    s = sub.add_parser("validate", help="re-check a plan file with the world model only")
    s.add_argument("scenario", help="the scenario the plan was made for")
    s.add_argument("plan", help="the plan file (JSON)")
    s.add_argument("--max-lines", type=int, default=50,
                   help="violation runs to print (default 50)")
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
    except Exception as exc:  # a bug: say so in one line unless asked for the traceback
        if args.debug:
            raise
        print(f"tamp-tether {args.command}: internal error (a bug): {type(exc).__name__}: "
              f"{exc} (rerun with --debug for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
