# The suction stack with the lower block on the left of the table, out of the right
# arm's reach: the right cup picks the block, hands it to the left cup in the air,
# and the left arm stacks it. Only the right cup's vacuum tube is modelled (the
# pulley handles one cable); it stays on the right hand, which keeps it clear of the
# handover and of the left arm's stacking while the slider follows it.
extends: suction_stack.yaml
name: suction_handover
description: Suction stack that needs a handover from the right cup to the left cup.
workcell:
  obstacles:
    - {name: lower_block, shape: box, size: [0.06, 0.06, 0.05],
       pose: {xyz: [0.45, 0.30, 0.94]}}
task:
  poses:
    stacked: {xyz: [0.45, 0.30, 0.992]}   # left hand only
planner:
  regrasp:
    # no regrasp spot in the middle of the table, where both arms reach: the block
    # goes from the right cup to the left one in the air
    spots_x: [0.40, 0.50]
    spots_y: [-0.35, 0.35]
    handover_positions: [[0.40, 0.0, 1.12], [0.35, 0.0, 1.20], [0.45, 0.0, 1.05],
                         [0.50, 0.0, 1.10]]
