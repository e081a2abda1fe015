"""Write a task in code, plan it with both robots, print the actions, write the replay.

Run: .venv/bin/python examples/plan_in_code.py [--out DIR] [--seed S]

The scenario is the Table I workcell (``scenarios/balancer/workcell.yaml``) with a
goal list of our own: the tool goes from the start to goal 2, then back to goal 1.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import tamp_tether as tt

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios" / "balancer"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=".", help="folder for the plan file and the replay page")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    scenario = tt.load_scenario({
        "extends": "workcell.yaml",          # relative to base_dir
        "name": "there_and_back",
        "task": {"goals": ["goal2", "goal1"]},
    }, base_dir=SCENARIOS)
    world = tt.build_world(scenario)
    plan = tt.solve(world, seed=args.seed)   # the scenario's method: tms+ams
    print(f"{scenario.name}: {plan.status} ({plan.method}, seed {plan.seed})")
    if plan.status in ("no_plan", "timeout"):
        print(f"  {plan.reason}")
        return 1
    for a in plan.actions:
        print(f"  {a['index']:2d} {a['start_time']:6.2f}-{a['end_time']:6.2f} s  "
              f"{a['description']}")
    m = plan.metrics
    print(f"  execution {m['execution_duration']:.1f} s (master alone "
          f"{m['master_only_duration']:.1f} s), cable clearance "
          f"{1000 * m['min_cable_clearance']:.1f} mm")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"  plan:   {plan.write(out / 'there_and_back.plan.json')}")
    print(f"  replay: {tt.write_replay(plan, out / 'there_and_back.html')}")
    return 0 if plan.ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
