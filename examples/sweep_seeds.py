"""Plan one task for several seeds on one world, and print a table.

Run: .venv/bin/python examples/sweep_seeds.py [SCENARIO] [--method tms] [--seeds 3]

The world is built once; every seed is a new plan on it (the same seed gives the
same plan, whether the world is new or reused).
"""

from __future__ import annotations

import argparse
import time

import tamp_tether as tt


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="balancer/task_iii.yaml",
                    help="a scenario file or the name of a shipped one")
    ap.add_argument("--method", default="tms", help="tms+ams, tms, cms or csh")
    ap.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1")
    args = ap.parse_args()

    world = tt.build_world(tt.load_scenario(args.scenario))
    print(f"{'seed':>4}  {'status':<16} {'actions':>7} {'handovers':>9} {'regrasps':>8} "
          f"{'planning [s]':>12} {'execution [s]':>13}")
    for seed in range(args.seeds):
        t0 = time.perf_counter()
        plan = tt.solve(world, method=args.method, seed=seed)
        wall = time.perf_counter() - t0
        m = plan.metrics
        run = plan.data.get("run", {})
        duration = m.get("execution_duration")
        print(f"{seed:>4}  {plan.status:<16} {len(plan.actions):>7} "
              f"{m.get('handovers', 0):>9} {m.get('regrasps', 0):>8} "
              f"{run.get('planning_time_total', wall):>12.2f} "
              f"{'-' if duration is None else f'{duration:.1f}':>13}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
