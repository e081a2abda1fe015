"""Time and memory of refusing hostile inputs (YAML bombs, huge files).

Run: .venv/bin/python benchmarks/bench_bad_inputs.py
Prints seconds and peak Python memory per input; asserts nothing (tests never
assert a time: tests/test_bad_inputs.py bounds the memory only).
"""

from __future__ import annotations

import contextlib
import platform
import tempfile
import time
import tracemalloc
from pathlib import Path

from tamp_tether.scenario import load_scenario
from tamp_tether.scenario.safeyaml import MAX_FILE_BYTES
from tamp_tether.world import build_world

CORPUS = Path(__file__).resolve().parents[1] / "tests" / "bad_inputs"
BOMBS = ["scenarios/alias_bomb_under_description", "scenarios/alias_bomb_under_gadget",
         "scenarios/alias_bomb_in_list", "scenarios/merge_key_bomb",
         "scenarios/deep_flow_nesting", "scenarios/deep_nesting_through_aliases",
         "scenarios/integer_of_5000_digits", "robots/robot_yaml_alias_bomb",
         "robots/urdf_entity_bomb"]


def _path(name: str) -> Path:
    p = CORPUS / f"{name}.yaml"
    return p if p.is_file() else CORPUS / name / "scenario.yaml"


def _measure(fn) -> tuple[float, float, str]:
    """(seconds without tracing, peak MB with tracing, what was raised)."""
    t0 = time.perf_counter()
    try:
        fn()
        raised = "nothing"
    except Exception as exc:  # whatever refused it is reported
        raised = type(exc).__name__
    seconds = time.perf_counter() - t0
    tracemalloc.start()
    with contextlib.suppress(Exception):
        fn()
    peak = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    return seconds, peak, raised


def main() -> None:
    print(f"{platform.processor() or platform.machine()}, Python {platform.python_version()}")
    print(f"{'input':45s} {'seconds':>8s} {'peak MB':>8s}  refused by")
    rows = []
    for name in BOMBS:
        p = _path(name)
        if name.startswith("robots/"):
            sc = load_scenario(p)
            rows.append((name, *_measure(lambda sc=sc: build_world(sc))))
        else:
            rows.append((name, *_measure(lambda p=p: load_scenario(p))))
    with tempfile.TemporaryDirectory() as tmp:
        big = Path(tmp) / "big.yaml"
        big.write_text("# " + "x" * (MAX_FILE_BYTES + 200_000) + "\nschema_version: 1\n")
        rows.append(("1.2 MB comment", *_measure(lambda: load_scenario(big))))
        dense = Path(tmp) / "dense.yaml"
        row = "[0.1, 0.2, 0.3]"
        n = (MAX_FILE_BYTES - 100) // (len(row) + 2)
        dense.write_text("x: [" + ", ".join([row] * n) + "]\n")
        rows.append(("1 MB of values", *_measure(lambda: load_scenario(dense))))
    for name, seconds, peak, raised in rows:
        print(f"{name:45s} {seconds:8.3f} {peak:8.1f}  {raised}")


if __name__ == "__main__":
    main()
