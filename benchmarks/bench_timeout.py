"""How close `tamp-tether solve --timeout S` stops to S.

Run: .venv/bin/python benchmarks/bench_timeout.py [--task ii] [--caps 1 3 6 10]
Each cap is one fresh `solve` process on a benchmark task; prints the job's wall time
as the plan file's ``run`` records it (from the start of planning; the cap itself
runs from the command's start, scenario loading included), the process's wall time
(Python's start-up and imports included), the job's overshoot of the cap and where
the cap stopped the run. Prints figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--task", default="ii")
    ap.add_argument("--caps", type=float, nargs="+", default=[1.0, 3.0, 6.0, 10.0])
    args = ap.parse_args()
    scenario = ROOT / f"scenarios/balancer/task_{args.task}.yaml"
    print(f"task {args.task}: cap [s], job wall [s], process wall [s], overshoot [%], status, "
          "where")
    with tempfile.TemporaryDirectory() as d:
        for cap in args.caps:
            out = Path(d) / f"cap{cap:g}.json"
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "tamp_tether.cli", "solve", str(scenario),
                            "--timeout", f"{cap:g}", "--out", str(out)], capture_output=True)
            wall = time.perf_counter() - t0
            plan = json.loads(out.read_text())
            job = plan["run"]["wall_time"]
            where = plan.get("reason", "")[:90]
            print(f"{cap:6.1f} {job:8.2f} {wall:8.2f} {100 * (job - cap) / cap:+7.1f}  "
                  f"{plan['status']:8s} {where}")


if __name__ == "__main__":
    main()
