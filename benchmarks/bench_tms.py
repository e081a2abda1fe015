"""Planning time of the master's TMS per benchmark task (median of N runs).

Run: .venv/bin/python benchmarks/bench_tms.py [--runs 5]
Each run is a fresh process (OMPL can be seeded once per process) with seed =
run index; the grasp cache is warm after the first run of the first task.
Prints figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TASKS = ("i", "ii", "iii", "iv", "v")


def run(task: str, seed: int, out: Path) -> dict:
    r = subprocess.run([sys.executable, "-m", "tamp_tether.cli", "solve",
                        str(ROOT / f"scenarios/balancer/task_{task}.yaml"), "--method", "tms",
                        "--seed", str(seed), "--out", str(out)], capture_output=True, text=True)
    if r.returncode != 0:
        return {"error": r.stderr.strip().splitlines()[-1] if r.stderr else f"exit {r.returncode}"}
    return json.loads(out.read_text())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    phases = ("world", "grasps_placements", "tms_search", "tms_motion", "cable_judge")
    print(f"TMS planning time, median of {args.runs} runs (seeds 0..{args.runs - 1}) [s]")
    print(f"{'task':5} {'total':>6} " + " ".join(f"{p:>17}" for p in phases)
          + "  handovers regrasps  status")
    with tempfile.TemporaryDirectory() as d:
        for task in TASKS:
            results = [run(task, s, Path(d) / f"{task}_{s}.json") for s in range(args.runs)]
            ok = [r for r in results if "error" not in r]
            if not ok:
                print(f"{task:5} failed: {results[0]['error']}")
                continue
            times = [r["metrics"]["planning_time"] for r in ok]
            total = statistics.median(sum(t.values()) for t in times)
            per = [statistics.median(t[p] for t in times) for p in phases]
            ho = statistics.median(r["metrics"]["handovers"] for r in ok)
            rg = statistics.median(r["metrics"]["regrasps"] for r in ok)
            status = ",".join(sorted({r["status"] for r in ok}))
            fails = len(results) - len(ok)
            print(f"{task:5} {total:6.2f} " + " ".join(f"{v:17.3f}" for v in per)
                  + f"  {ho:9.0f} {rg:8.0f}  {status}" + (f" ({fails} failed)" if fails else ""))


if __name__ == "__main__":
    main()
