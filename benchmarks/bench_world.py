"""Throughput of the world model: FK, full collision check, IK.

Run: .venv/bin/python benchmarks/bench_world.py [--n N]
Prints figures; asserts nothing (tests never assert a time).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from tamp_tether.geometry import pose
from tamp_tether.scenario import load_scenario
from tamp_tether.world import IKOptions, PoseTarget, Scene, build_world
from tamp_tether.world.collision import Attached

ROOT = Path(__file__).resolve().parents[1]


def per_call_us(fn, args_list) -> float:
    t = time.perf_counter()
    for a in args_list:
        fn(*a)
    return (time.perf_counter() - t) / len(args_list) * 1e6


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=5000, help="calls per figure")
    n = ap.parse_args().n
    sc = load_scenario(ROOT / "scenarios/balancer/task_i.yaml")
    t0 = time.perf_counter()
    world = build_world(sc)
    build_s = time.perf_counter() - t0
    kin, cw = world.kin, world.collision
    rng = np.random.default_rng(0)
    qs = [np.clip(world.home + rng.normal(0, 0.05, kin.nq), kin.lower, kin.upper)
          for _ in range(n)]

    model, data = kin.model, kin.model.createData()
    fk = per_call_us(lambda q: pin.forwardKinematics(model, data, q), [(q,) for q in qs])
    fk_frame = per_call_us(lambda q: kin.tcp_pose(q, "master.rarm"), [(q,) for q in qs])

    # The full scene: both robots, table, a tool carried by the master's right
    # hand, the slider in the assistant's left hand, two cable capsules.
    anchor = np.array(sc.gadget.params["anchor"], dtype=float)
    slider = np.array([0.45, -0.25, 1.25])
    cable = ((np.array([0.40, -0.35, 1.05]), slider - [0, 0, 0.02]),
             (slider + [0, 0, 0.02], anchor))
    full = Scene(tool=Attached("master.rarm", pose((0.0, 0.0, 0.0))), cable=cable,
                 slider=Attached("assistant.larm", np.eye(4)))
    free = [q for q in qs if not cw.in_collision(q, full)]
    full_us = per_call_us(lambda q: cw.in_collision(q, full), [(q,) for q in free])
    robots_us = per_call_us(lambda q: cw.in_collision(q, Scene()), [(q,) for q in free])
    # The cable moving at every query (the assistant planner's case)
    moving = []
    for q in free:
        d = rng.normal(0, 0.01, 3)
        c = ((cable[0][0] + d, cable[0][1] + d), (cable[1][0] + d, cable[1][1]))
        moving.append((q, Scene(tool=full.tool, cable=c, slider=full.slider)))
    moving_us = per_call_us(cw.in_collision, moving)
    n_pairs = cw.n_active_pairs(full)
    clear_us = per_call_us(lambda q: cw.clearance(q, full), [(q,) for q in free[:500]])

    # IK: targets from FK of random configurations; cold (from home) and warm
    # (from a configuration 0.05 rad away, as along a path).
    a = kin.arms["master.rarm"]
    cold, warm, ok_cold, ok_warm = [], [], 0, 0
    for _ in range(300):
        q = world.home
        q[a.q_index] = rng.uniform(a.lower * 0.8, a.upper * 0.8)
        T = kin.tcp_pose(q, "master.rarm")
        t = time.perf_counter()
        r = world.ik.solve(world.home, [PoseTarget(a.tcp_frame, T)], ["master.rarm"],
                           IKOptions(restarts=8), rng)
        cold.append(time.perf_counter() - t)
        ok_cold += r.converged
        q0 = q.copy()
        q0[a.q_index] += rng.normal(0, 0.05, 6)
        t = time.perf_counter()
        r = world.ik.solve(q0, [PoseTarget(a.tcp_frame, T)], ["master.rarm"])
        warm.append(time.perf_counter() - t)
        ok_warm += r.converged

    # A pair mode's query data, made when the mode is met (again, once dropped): a
    # copy of the never-queried template against building it afresh
    cw.data_evictions = max(cw.data_evictions, 1)  # as in a world that has dropped one
    cw._mode_data()
    t = time.perf_counter()
    for _ in range(50):
        cw._mode_data()
    mode_copy_ms = (time.perf_counter() - t) / 50 * 1e3
    t = time.perf_counter()
    for _ in range(50):
        gd = cw._new_data()
        for req in gd.collisionRequests:
            req.enable_contact = True
    mode_build_ms = (time.perf_counter() - t) / 50 * 1e3

    print(f"machine: {platform.processor() or platform.machine()}, python "
          f"{platform.python_version()}, pinocchio {pin.__version__}")
    print(f"world build: {build_s * 1e3:.0f} ms, {kin.nq} joints, "
          f"{len(cw.body_names)} bodies, {n_pairs} active pairs in the full scene")
    print(f"FK (30 joints, pinocchio only): {fk:.2f} us/call")
    print(f"FK + one frame pose (tamp-tether API): {fk_frame:.2f} us/call")
    print(f"collision, robots + table only: {robots_us:.1f} us/check")
    print(f"collision, full scene (both robots, table, carried tool, slider, 2 cable "
          f"capsules), cable fixed: {full_us:.1f} us/check ({len(free)} free configurations)")
    print(f"collision, full scene, cable moved every check: {moving_us:.1f} us/check")
    print(f"minimum distance, full scene: {clear_us:.1f} us/query")
    print(f"a pair mode's query data ({len(cw.geom_model.collisionPairs)} pairs): "
          f"{mode_copy_ms:.2f} ms copied from the template, {mode_build_ms:.2f} ms built")
    print(f"IK 1 arm from home (<= 8 restarts): median {statistics.median(cold) * 1e3:.3f} ms, "
          f"converged {ok_cold}/300")
    print(f"IK 1 arm warm start (0.05 rad away): median {statistics.median(warm) * 1e3:.3f} ms, "
          f"converged {ok_warm}/300")


if __name__ == "__main__":
    main()
