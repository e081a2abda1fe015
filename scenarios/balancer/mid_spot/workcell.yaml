# The Table I workcell with one more regrasp spot in the middle of the table, where
# both master hands reach: the tool crosses the table by a regrasp there instead of a
# handover in the air. Fewer, shorter actions than the paper's layout (a quick demo
# and the test suite's benchmark fixture); the paper's benchmark is ../workcell.yaml.
extends: ../workcell.yaml
name: balancer-workcell-mid-spot
description: Table I workcell with a regrasp spot in the middle of the table.
planner:
  regrasp:
    spots_y: [-0.35, 0.0, 0.35]
    handover_positions: [[0.40, 0.0, 1.12], [0.35, 0.0, 1.20]]
