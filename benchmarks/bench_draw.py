"""Time and memory of drawing the random suite's tasks (what `bench --random` does first).

Run: .venv/bin/python benchmarks/bench_draw.py [--tasks 50] [--seed 0] [--goals 3]
     [--suite benchmarks/random_suite.yaml] [--out DIR]
Prints the wall time, the peak resident memory and the candidate poses checked;
asserts nothing (tests never assert a time).
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from collections import Counter
from pathlib import Path

from tamp_tether import suite

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--goals", type=int, default=3)
    ap.add_argument("--suite", default=str(ROOT / "benchmarks" / "random_suite.yaml"))
    ap.add_argument("--out", default=None, help="folder for the task files (default: a "
                    "temporary one, removed)")
    a = ap.parse_args()
    spec = suite.load_suite(a.suite)
    tally: Counter = Counter()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(a.out) if a.out else Path(tmp)
        t = time.perf_counter()
        paths = suite.draw_tasks(a.tasks, a.seed, a.goals, out, spec, tally)
        wall = time.perf_counter() - t
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"draw: {len(paths)} tasks of {a.goals} goals (seed {a.seed}, {Path(a.suite).name})")
    print(f"  wall {wall:.1f} s ({wall / max(len(paths), 1):.2f} s a task), "
          f"{tally['poses']} candidate poses checked ({wall / max(tally['poses'], 1) * 1e3:.0f} "
          f"ms each), {tally['variants']} cells drawn")
    print(f"  peak resident memory {peak:.0f} MiB")


if __name__ == "__main__":
    main()
