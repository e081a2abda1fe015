# The benchmark workcell of the paper's Table I (Sanchez, Wan, Koyama, Harada 2020):
# a master NEXTAGE behind the table, an assistant NEXTAGE facing it across the
# table, a tool balancer above, an electric screwdriver with its cable leaving
# its back end. World frame on the floor under the master; SI units.
schema_version: 1
name: balancer-workcell
description: Shared workcell of the Table I benchmark tasks.
robots:
  master:
    model: nextage
    end_effector: gripper
    base: {xyz: [0.0, 0.0, 0.97], rpy: [0, 0, 0]}
  assistant:
    model: nextage
    end_effector: gripper
    base: {xyz: [1.2, 0.0, 0.97], rpy: [0, 0, 180 deg]}
workcell:
  table:
    top: 0.915
    center: [0.6, 0.0]
    size: [0.7, 1.2, 0.05]
tool:
  name: screwdriver
  # Tool frame: centre of the body; x towards the bit; the cable leaves the back (-x).
  shapes:
    - {name: body, shape: box, size: [0.18, 0.05, 0.04]}
    - {name: bit, shape: cylinder, radius: 0.006, length: 0.07,
       pose: {xyz: [0.125, 0, 0], rpy: [0, 90 deg, 0]}}
  mass: 1.0
  com: [0.01, 0.0, 0.0]
  cable_attach: {xyz: [-0.09, 0, 0], rpy: [0, -90 deg, 0]}
cable:
  radius: 0.004
  slider: {size: [0.03, 0.03, 0.03], offset: 0.03}
  omega: 0.325
  theta: [30 deg, 60 deg]
  gamma: [0 deg, 60 deg, 120 deg, 180 deg, 240 deg, 300 deg]
gadget:
  type: balancer
  anchor: [0.55, 0.0, 1.75]
  tension: 10.0
task:
  # T_world_tool of the tool resting on the table (body face down: z = top + 0.02).
  poses:
    start: {xyz: [0.40, -0.30, 0.935], rpy: [0, 0, 0]}
    goal1: {xyz: [0.45, -0.10, 0.935], rpy: [0, 0, 30 deg]}
    goal2: {xyz: [0.35, -0.15, 0.935], rpy: [0, 0, -60 deg]}
    goal3: {xyz: [0.50, -0.25, 0.935], rpy: [0, 0, 90 deg]}
    goal4: {xyz: [0.40, 0.30, 0.935], rpy: [0, 0, 0]}
    goal5: {xyz: [0.50, 0.25, 0.935], rpy: [0, 0, 45 deg]}
  start: start
  goals: [goal1]
planner:
  seed: 0
  time_limit: 60
  method: tms+ams
