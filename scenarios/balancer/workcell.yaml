# The benchmark workcell of the paper's Table I (Sanchez, Wan, Koyama, Harada 2020):
# a master NEXTAGE behind the table, an assistant NEXTAGE facing it across the
# table, a tool balancer above, an electric screwdriver with its cable leaving
# the top of its body near the back end. World frame on the floor under the master; SI units.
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
    base: {xyz: [1.02, 0.0, 0.97], rpy: [0, 0, 180 deg]}
    # both arms stretched out to the sides: a hand that waits is off the table (TCP
    # 0.70 m to the side of the assistant, 0.79 m from the master). The arms clear the
    # assistant's own torso by 22 mm; the earlier J0 +-86 deg put both upper arms into
    # its chest and against each other behind it.
    home: {LARM_JOINT0: 60 deg, LARM_JOINT1: -100 deg, LARM_JOINT2: -10 deg,
           RARM_JOINT0: -60 deg, RARM_JOINT1: -100 deg, RARM_JOINT2: -10 deg}
workcell:
  table:
    top: 0.915
    center: [0.525, 0.0]
    size: [0.75, 1.2, 0.05]
tool:
  name: screwdriver
  # Tool frame: centre of the body; x towards the bit; z up. The cable leaves the
  # top face 7 cm behind the centre, upwards (attach frame z = cable exit axis).
  shapes:
    - {name: body, shape: box, size: [0.18, 0.05, 0.04]}
    - {name: bit, shape: cylinder, radius: 0.006, length: 0.07, graspable: false,
       pose: {xyz: [0.125, 0, 0], rpy: [0, 90 deg, 0]}}
  mass: 1.0
  com: [0.01, 0.0, 0.0]
  cable_attach: {xyz: [-0.07, 0, 0.02], rpy: [0, 0, 0]}
cable:
  radius: 0.004
  slider: {size: [0.03, 0.03, 0.03], offset: 0.03}
  omega: 0.325
  theta: [30 deg, 60 deg]
  gamma: [0 deg, 60 deg, 120 deg, 180 deg, 240 deg, 300 deg]
gadget:
  type: balancer
  anchor: [0.70, 0.0, 1.80]
  tension: 10.0
task:
  # T_world_tool of the tool resting on the table (body face down: z = top + 0.02).
  # The cable leaves the top of the body near its back end, so the poses turn the
  # back towards the assistant (yaw near 180 deg) or sideways: a back turned to the
  # master puts the cable under the master's own wrist.
  poses:
    start: {xyz: [0.40, -0.40, 0.935], rpy: [0, 0, 180 deg]}  # right hand only
    goal1: {xyz: [0.50, -0.30, 0.935], rpy: [0, 0, 90 deg]}   # right hand only
    goal2: {xyz: [0.50, -0.20, 0.935], rpy: [0, 0, -90 deg]}  # right hand only
    # the start turned 120 deg (right hand only)
    goal3: {xyz: [0.50, -0.30, 0.935], rpy: [0, 0, 60 deg]}   # right hand only
    goal4: {xyz: [0.40, 0.40, 0.935], rpy: [0, 0, 180 deg]}   # left hand only
    goal5: {xyz: [0.50, 0.30, 0.935], rpy: [0, 0, -90 deg]}   # left hand only
  start: start
  goals: [goal1, goal2, goal3, goal4, goal5]
planner:
  seed: 0
  time_limit: 600   # wall-clock safety cap of one job [s]; planner decisions count work
  method: tms+ams
  regrasp:
    # Regrasp spots on each side of the table only: the right hand reaches the right
    # ones, the left hand the left ones, and no spot is reachable by both, so the
    # tool crosses the table by a handover in the air, as in the paper. Handover
    # poses: the default positions in front of the master's shoulders
    # (handover_offsets), the cable exit upright or leaning towards the assistant.
    # (mid_spot.yaml adds a spot in the middle, where both hands reach.)
    spots_x: [0.40, 0.50]
    spots_y: [-0.35, 0.35]
    yaws: [0 deg, 90 deg, 180 deg, -90 deg]
