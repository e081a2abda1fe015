"""How planning time and memory grow with the number of goals and of grasp samples.

Run: .venv/bin/python benchmarks/bench_scaling.py [--methods tms,tms+ams] [--seed 1]
         [--goals 1,3,6,9,12] [--density 1,2,4] [--png docs/scaling.png]

- Goals: the first K goals of ``scenarios/balancer/long_task.yaml`` (12 goals over the
  five Table I goal poses), every other key as in the file.
- Grasp samples: task i with the master's grasp sampler's ``approach_steps`` and
  ``positions`` scaled so that it draws about 1x, 2x, 4x the default number of grasps
  (the count reached is printed: the sampler drops grasps that do not fit).

Every run is a fresh process running the whole job (plan, time, validate: what
``tamp-tether solve`` does, without writing a file) with the grasp cache warm (one
untimed run of each density first) and the regrasp graph's node verdicts computed,
not read from disk (``TMSOptions.node_cache`` off). Printed per run: planning time (the plan's
``planning_time_total``) and the process's peak resident memory (``ru_maxrss``), and
the ratios the speed issue asks about. Asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

from tamp_tether.task.grasps import GraspOptions

ROOT = Path(__file__).resolve().parents[1]
LONG = ROOT / "scenarios/balancer/long_task.yaml"
TASK_I = ROOT / "scenarios/balancer/task_i.yaml"
#: The default grasp sampler's settings, which each density scales.
BASE_STEPS, BASE_POSITIONS = GraspOptions().approach_steps, GraspOptions().positions
#: A run's status when it made a plan (its planning time is a plan's).
PLANNED = ("success", "cable_collision")

CHILD = r"""
import json, resource, sys, time
from pathlib import Path
import yaml
from tamp_tether.api import load_scenario
from tamp_tether.job import run_job
from tamp_tether.solver import SolveOptions
from tamp_tether.task.tms import TMSOptions
from tamp_tether.task.grasps import GraspOptions
args = json.loads(sys.argv[1])
data = yaml.safe_load(open(args["scenario"]).read())
if args.get("goals"):
    data["task"]["goals"] = data["task"]["goals"][:args["goals"]]
sc = load_scenario(data, Path(args["scenario"]).parent)
grasps = GraspOptions(approach_steps=args["steps"], positions=args["positions"])
opt = SolveOptions(method=args["method"], seed=args["seed"],
                   tms=TMSOptions(grasps=grasps, node_cache=False))
t0 = time.perf_counter()
job = run_job(sc, None, opt)
wall = time.perf_counter() - t0
d = job.data
print(json.dumps({"status": d.get("status"), "planning": d["run"].get("planning_time_total"),
                  "wall": wall, "grasps": len(d.get("grasps", [])),
                  "nodes": d.get("metrics", {}).get("nodes_evaluated"),
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def child(**args) -> dict:
    r = subprocess.run([sys.executable, "-c", CHILD, json.dumps(args)], capture_output=True,
                       text=True, cwd=ROOT)
    if r.returncode != 0:
        return {"status": "crash", "error": (r.stderr.strip().splitlines() or ["?"])[-1]}
    return json.loads(r.stdout.strip().splitlines()[-1])


def density(k: float) -> tuple[int, int]:
    """Sampler settings drawing about k times the default's grasps."""
    f = math.sqrt(k)
    return round(BASE_STEPS * f), round(BASE_POSITIONS * f)


def line(label: str, r: dict) -> str:
    if r.get("status") == "crash":
        return f"{label:<24} crash: {r['error']}"
    p = r["planning"]
    return (f"{label:<24} {r['status']:<16} planning {p if p is None else round(p, 2):>8} s  "
            f"wall {r['wall']:7.1f} s  grasps {r['grasps']:4d}  nodes {r['nodes']}  "
            f"peak {r['rss_mb']:6.0f} MB")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--methods", default="tms,tms+ams")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--goals", default="1,3,6,9,12")
    ap.add_argument("--density", default="1,2,4")
    ap.add_argument("--png", default="", help="write the plot here (matplotlib)")
    a = ap.parse_args()
    methods = a.methods.split(",")
    goals = [int(x) for x in a.goals.split(",") if x]
    dens = [float(x) for x in a.density.split(",") if x]
    results: dict[str, dict] = {"goals": {}, "density": {}}
    for k in dens:  # warm the grasp cache of every density
        steps, pos = density(k)
        child(scenario=str(TASK_I), method="tms", seed=a.seed, steps=steps, positions=pos,
              goals=0)
    print(f"seed {a.seed}; goals: first K of {LONG.relative_to(ROOT)}")
    for m in methods:
        for k in goals:
            r = child(scenario=str(LONG), method=m, seed=a.seed, steps=BASE_STEPS,
                      positions=BASE_POSITIONS, goals=k)
            results["goals"][f"{m}/{k}"] = r
            print(line(f"{m} {k} goals", r), flush=True)
    print(f"grasp density: {TASK_I.relative_to(ROOT)}")
    for m in methods:
        for k in dens:
            steps, pos = density(k)
            r = child(scenario=str(TASK_I), method=m, seed=a.seed, steps=steps, positions=pos,
                      goals=0)
            results["density"][f"{m}/{k}"] = r
            print(line(f"{m} x{k:g} ({steps}x{pos})", r), flush=True)

    def ratio(group: str, m: str, hi, lo) -> str:
        r_hi, r_lo = results[group].get(f"{m}/{hi}", {}), results[group].get(f"{m}/{lo}", {})
        if not (_planned(r_hi) and _planned(r_lo)):
            return "n/a (no plan)"
        return f"{r_hi['planning'] / r_lo['planning']:.2f}x"

    for m in methods:
        if 12 in goals and 3 in goals:
            print(f"{m}: 12 goals / 3 goals = {ratio('goals', m, 12, 3)} (target <= 4.5x)")
        if 4.0 in dens and 1.0 in dens:
            print(f"{m}: 4x grasp samples / 1x = {ratio('density', m, 4.0, 1.0)} "
                  "(target <= 2x)")
    peak = max((r.get("rss_mb", 0) for g in results.values() for r in g.values()), default=0)
    print(f"largest peak resident memory of a run: {peak:.0f} MB (target <= 400 MB)")
    if a.png:
        plot(results, methods, goals, dens, Path(a.png))


def _planned(r: dict) -> bool:
    return r.get("status") in PLANNED and bool(r.get("planning"))


def plot(results, methods, goals, dens, path: Path) -> None:
    """Planning time of the runs that made a plan, against the goals and the grasps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for m in methods:
        xs, ys = [], []
        for k in goals:
            r = results["goals"].get(f"{m}/{k}", {})
            if _planned(r):
                xs.append(k)
                ys.append(r["planning"])
        ax1.plot(xs, ys, "o-", label=m)
        xs, ys = [], []
        for k in dens:
            r = results["density"].get(f"{m}/{k}", {})
            if _planned(r):
                xs.append(r["grasps"])
                ys.append(r["planning"])
        ax2.plot(xs, ys, "o-", label=m)
    ax1.set(xlabel="goals (first K of long_task.yaml)", ylabel="planning time [s]",
            title="Time against the number of goals", yscale="log")
    ax2.set(xlabel="master grasps the method uses (task i)", ylabel="planning time [s]",
            title="Time against grasp samples", yscale="log")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=100)
    tmp.replace(path)
    print(f"plot written to {path}")


if __name__ == "__main__":
    main()
