"""Planning time per benchmark task (median of N runs) of one method.

Run: .venv/bin/python benchmarks/bench_solve.py [--method tms+ams] [--runs 5] [--warm]
         [--jobs 1] [--keep DIR]
Each run is a fresh process (`tamp-tether solve`) with seed = run index and its own
empty cache folder (TAMP_TETHER_CACHE): the grasps and the regrasp graph's node
verdicts are computed (cold). With --warm the same solve runs once before, untimed,
in that folder: the timed run reads them from disk (warm). ``--jobs``: the solve's
(default 1: one process; the plan is the same for any number). ``--keep DIR``: the
plan files are kept there (``<task>_<seed>.json``).
Prints figures (a failed run is counted and its message shown); asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TASKS = ("i", "ii", "iii", "iv", "v")


PHASES = {
    "tms": ("world", "grasps_placements", "tms_search", "tms_motion", "cable_judge"),
    "tms+ams": ("world", "grasps_placements", "tms_search", "tms_motion", "ams", "smoothing",
                "holds"),
}


def run(task: str, method: str, seed: int, out: Path, warm: bool = False, jobs: int = 1
        ) -> dict:
    cache = out.with_suffix(".cache")
    env = {**os.environ, "TAMP_TETHER_CACHE": str(cache)}
    cmd = [sys.executable, "-m", "tamp_tether.cli", "solve",
           str(ROOT / f"scenarios/balancer/task_{task}.yaml"), "--method", method,
           "--seed", str(seed), "--out", str(out), "--jobs", str(jobs)]
    if warm:
        subprocess.run(cmd, capture_output=True, text=True, env=env)
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    plan = json.loads(out.read_text()) if out.exists() else {}
    if "metrics" not in plan:  # no plan (a Δ plan of tms exits 1 but is a plan)
        return {"error": r.stderr.strip().splitlines()[-1] if r.stderr else f"exit {r.returncode}"}
    return plan


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--method", choices=sorted(PHASES), default="tms+ams")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--warm", action="store_true",
                    help="time a second solve, its grasps and node verdicts read from disk")
    ap.add_argument("--jobs", type=int, default=1, help="the solve's --jobs (default 1)")
    ap.add_argument("--keep", type=Path, default=None, help="keep the plan files here")
    args = ap.parse_args()
    phases = PHASES[args.method]
    print(f"{args.method} planning time, median of {args.runs} runs "
          f"(seeds 0..{args.runs - 1}), {'warm' if args.warm else 'cold'} caches, "
          f"--jobs {args.jobs} [s]")
    print(f"{'task':5} {'total':>6} " + " ".join(f"{p:>17}" for p in phases)
          + "  handovers regrasps holds replans  min clearance [mm]  status")
    with tempfile.TemporaryDirectory() as d:
        keep = args.keep or Path(d)
        keep.mkdir(parents=True, exist_ok=True)
        for task in TASKS:
            results = [run(task, args.method, s, keep / f"{task}_{s}.json", args.warm,
                           args.jobs) for s in range(args.runs)]
            ok = [r for r in results if "error" not in r]
            for s, r in enumerate(results):
                if "error" in r:
                    print(f"{task:5} seed {s} failed: {r['error'][:300]}")
            if not ok:
                continue
            times = [r["run"]["planning_time"] for r in ok]
            total = statistics.median(sum(t.values()) for t in times)
            per = [statistics.median(t[p] for t in times) for p in phases]
            ho = statistics.median(r["metrics"]["handovers"] for r in ok)
            rg = statistics.median(r["metrics"]["regrasps"] for r in ok)
            hd = statistics.median(r["metrics"]["holds"] for r in ok)
            rp = statistics.median(r["metrics"]["master_replans_for_the_assistant"] for r in ok)
            cl = min(r["metrics"]["min_cable_clearance"] for r in ok)
            status = ",".join(sorted({r["status"] for r in ok}))
            fails = len(results) - len(ok)
            print(f"{task:5} {total:6.2f} " + " ".join(f"{v:17.3f}" for v in per)
                  + f"  {ho:9.0f} {rg:8.0f} {hd:5.0f} {rp:7.0f}  {cl * 1000:18.1f}  {status}"
                  + (f" ({fails} of {len(results)} failed)" if fails else ""))


if __name__ == "__main__":
    main()
