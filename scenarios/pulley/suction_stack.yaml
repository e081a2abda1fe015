# The paper's pulley experiment (Sanchez et al. 2020, Fig. 11): the master picks a
# plastic block with a suction cup and puts it down on top of another block. The
# cable is the cup's vacuum tube: it leaves the right cup, not the block, so it
# moves with the right hand whether or not the hand holds the block. It runs from
# the cup through the slider (assistant's left hand) to the motorized pulley
# (assistant's right hand), which winds it in and pays it out on command.
extends: workcell.yaml
name: suction_stack
description: Suction-cup pick of a block and stack on another block, vacuum tube on the pulley.
robots:
  master:
    end_effector: suction
    # the right cup held straight down over the table, wrist roll 0 (its tube then
    # leaves upwards, away from the forearm)
    home: {RARM_JOINT0: 0.017, RARM_JOINT1: -0.730, RARM_JOINT2: -2.130,
           RARM_JOINT3: 0.776, RARM_JOINT4: 1.192, RARM_JOINT5: 0.0}
workcell:
  obstacles:
    # the lower (red) block, fixed on the table
    - {name: lower_block, shape: box, size: [0.06, 0.06, 0.05],
       pose: {xyz: [0.50, -0.15, 0.94]}}
tool:
  name: block
  # the upper (green) block: a 5 cm cube, tool frame at its centre
  shapes:
    - {name: body, shape: box, size: [0.05, 0.05, 0.05]}
  mass: 0.05
  com: [0.0, 0.0, 0.0]
  cable_attach: null        # the block has no cable: the tube is on the cup
cable:
  hand:
    arm: rarm
    # a side fitting on the cup body, 4 cm off its axis and 6 cm behind the tip, on
    # its TCP -x side (away from the forearm at wrist roll 0; it turns with the
    # wrist); the tube leaves it 15 deg off the cup axis, outwards (TCP frame: z
    # along the approach)
    attach: {xyz: [-0.04, 0.0, -0.06], rpy: [0, -165 deg, 0]}
task:
  poses:
    start: {xyz: [0.40, -0.35, 0.94]}      # on the table, right hand only
    # on the lower block, 2 mm above its top face (0.965 m)
    stacked: {xyz: [0.50, -0.15, 0.992]}
  start: start
  goals: [stacked]
