"""What the master's stops at the corners of its checked path cost.

Run: .venv/bin/python benchmarks/bench_corners.py [SCENARIO ...] [--radii 0.05,0.1,0.2]

The master's plan (``--method tms``: the master's motion does not depend on the
assistant) is timed segment by segment, rest to rest, as the planner times it. Between
two contact events an arm makes a chain of segments: after a release it departs, moves
free and approaches the next grasp; after a grasp it lifts, carries and lowers. Each
joint between two of them is a corner of the checked path, and the arm stops there.

Each chain is timed again as one move, with every corner cut by a quadratic blend in
joint space that leaves the path ``r`` [rad] (joint-space distance along the path)
before the corner and joins it ``r`` after (at most 45 % of either segment), with the
same ``time_move`` and limits; ``r`` = 0 joins the segments through their corners
(one time-optimal pass over the checked path itself). Printed per scenario and
radius: the master's duration rest to rest, joined with rounded corners, the
change, and how far the hand's TCP
leaves the checked path (the largest distance from a rounded TCP position to the
checked path's TCP positions, both paths sampled every 0.002 rad): what the planner would have to
check again before it could drop a stop. Asserts nothing.
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

import numpy as np

from tamp_tether.motion.paths import densify
from tamp_tether.scenario.loader import load_scenario
from tamp_tether.solver import SolveOptions, solve
from tamp_tether.timing.parametrize import time_move

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = [ROOT / "scenarios/balancer/task_i.yaml", ROOT / "scenarios/balancer/task_iv.yaml",
           ROOT / "scenarios/pulley/suction_stack.yaml", ROOT / "scenarios/pulley/power_cord.yaml"]
#: Consecutive segments of one arm with no contact event between them.
FLOWS = {("depart", "free"), ("free", "approach"), ("depart", "approach"),
         ("lift", "carry"), ("carry", "lower"), ("lift", "lower")}
#: Joint step [rad] of the paths timed (the planner's samples of a master-only plan).
STEP = 0.05


def chains(actions) -> list[list]:
    """The plan's segments, grouped into chains of one arm between contact events."""
    segs = [s for a in actions for s in a.segments]
    out = [[segs[0]]]
    for a, b in itertools.pairwise(segs):
        if a.arm == b.arm and (a.kind, b.kind) in FLOWS:
            out[-1].append(b)
        else:
            out.append([b])
    return out


def _length(path: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


def _cut(path: np.ndarray, r: float) -> int:
    """Index of the first point at least ``r`` along ``path`` from its start."""
    acc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    return int(min(np.searchsorted(acc, r), len(path) - 1))


def rounded(paths: list[np.ndarray], r: float) -> np.ndarray:
    """The paths joined, each corner replaced by a quadratic blend over ``r`` on each
    side (its control point: the corner); ``r`` = 0: joined as they are, through the
    corners."""
    if r <= 0.0:
        return np.vstack([paths[0], *(p[1:] for p in paths[1:])])
    pts = [densify(p, 0.01) for p in paths]
    out = pts[0]
    for p in pts[1:]:
        corner = out[-1]
        back = out[::-1]
        ia = _cut(back, min(r, 0.45 * _length(back)))
        ib = _cut(p, min(r, 0.45 * _length(p)))
        a, b = back[ia], p[ib]
        t = np.linspace(0.0, 1.0, 30)[1:, None]
        blend = (1 - t) ** 2 * a + 2 * t * (1 - t) * corner + t * t * b
        out = np.vstack([out[: len(out) - ia], blend, p[ib + 1:]])
    return out


def tcp_gap(kin, q_full, arm: str, idx, checked: np.ndarray, rounded_path: np.ndarray) -> float:
    """Largest distance [m] from a TCP position of ``rounded_path`` to the nearest TCP
    position of ``checked`` (both densified)."""
    def tcps(path):
        q = np.array(q_full, dtype=float)
        out = []
        for row in densify(path, 0.002):
            q[idx] = row
            out.append(kin.tcp_pose(q, arm)[:3, 3])
        return np.array(out)
    a, b = tcps(checked), tcps(rounded_path)
    return float(max(np.min(np.linalg.norm(a - p, axis=1)) for p in b))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", type=Path, default=DEFAULT)
    ap.add_argument("--radii", default="0,0.05,0.1,0.2")
    args = ap.parse_args(argv)
    radii = [float(x) for x in args.radii.split(",")]
    print("scenario | corners | rest to rest [s] | " + " | ".join(
        f"r={r:g} rad: joined [s], change, TCP off the path [mm]" for r in radii))
    for path in args.scenarios:
        sol = solve(load_scenario(path), SolveOptions(method="tms"))
        kin = sol.world.kin
        vmax = np.asarray(kin.velocity_limits, dtype=float)
        amax = np.asarray(kin.acceleration_limits, dtype=float)
        lower, upper = np.asarray(kin.lower), np.asarray(kin.upper)
        groups = chains(sol.actions)
        apart = 0.0
        joined = dict.fromkeys(radii, 0.0)
        gap = dict.fromkeys(radii, 0.0)
        corners = 0
        for ch in groups:
            idx = kin.arms[ch[0].arm].q_index
            lim = (vmax[idx], amax[idx], 0.02, lower[idx], upper[idx])
            t_apart = sum(time_move(densify(s.path, STEP), *lim).duration for s in ch)
            apart += t_apart
            corners += len(ch) - 1
            for r in radii:
                if len(ch) == 1:
                    joined[r] += t_apart
                    continue
                path_r = rounded([s.path for s in ch], r)
                joined[r] += time_move(densify(path_r, STEP), *lim).duration
                checked = np.vstack([s.path for s in ch])
                gap[r] = max(gap[r], tcp_gap(kin, sol.task.q_start, ch[0].arm, idx, checked,
                                             path_r))
        cells = [f"{joined[r]:.2f}, {100 * (joined[r] / apart - 1):+.1f} %, {1000 * gap[r]:.0f}"
                 for r in radii]
        print(f"{path.relative_to(ROOT) if path.is_relative_to(ROOT) else path} | {corners} | "
              f"{apart:.2f} | " + " | ".join(cells))


if __name__ == "__main__":
    main()
