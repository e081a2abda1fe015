"""The validator's cost with and without the certified clearance check.

    python benchmarks/bench_certify.py SCENARIO PLAN [SCENARIO PLAN ...] [--runs N]

Per plan: the samples re-checked, the plain validation's time, the time with
``certify=True`` and the difference (the certified check's cost), each the fastest
of ``--runs`` runs in this process (the world is built once, outside the timing),
and the certified minimum per class [mm].
"""

from __future__ import annotations

import argparse
import time

import tamp_tether as tt


def _fastest(world, plan, certify: bool, runs: int):
    best, out = float("inf"), None
    for _ in range(runs):
        t = time.perf_counter()
        out = tt.validate(world, plan, certify=certify)
        best = min(best, time.perf_counter() - t)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", help="SCENARIO PLAN pairs")
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    if len(args.files) % 2:
        ap.error("expected SCENARIO PLAN pairs")
    for scen, plan_file in zip(args.files[::2], args.files[1::2], strict=True):
        world = tt.build_world(tt.load_scenario(scen))
        plan = tt.Plan.read(plan_file)
        plain, report = _fastest(world, plan, False, args.runs)
        full, report = _fastest(world, plan, True, args.runs)
        c = report.certified
        mins = ", ".join(f"{k} {v * 1000:.2f}" for k, v in c.minimum.items() if v is not None)
        print(f"{plan_file}: {report.samples} samples; plain {plain:.2f} s, certify "
              f"{full:.2f} s, the certified check {full - plain:.2f} s "
              f"({c.intervals} intervals, {c.splits} split, {len(c.uncertified)} runs not "
              f"certified); certified minimum [mm]: {mins}")


if __name__ == "__main__":
    main()
