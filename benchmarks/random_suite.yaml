# The random-task suite of issue 14's target: `tamp-tether bench --random 50 --seed 0
# --suite benchmarks/random_suite.yaml`. Every task is the Table I workcell with, drawn
# per task: 0-2 boxes on the table, one of three tools, one of three balancer anchors.
# The goal poses (both sides of the table, any yaw) are drawn by the bench itself
# and kept only where `check --method tms+ams` accepts them (docs/benchmark.md).
base: ../scenarios/balancer/workcell.yaml
obstacles:
  count: [0, 2]
  size: [[0.04, 0.04, 0.04], [0.10, 0.10, 0.10]]
tools:
  - {}                       # the Table I screwdriver: cable up from the back of the body
  - shapes:                  # a bigger driver, cable up from further back
      - {name: body, shape: box, size: [0.22, 0.06, 0.05]}
    cable_attach: {xyz: [-0.09, 0, 0.025], rpy: [0, 0, 0]}
    mass: 1.4
  - cable_attach: {xyz: [-0.09, 0, 0.0], rpy: [0, -60 deg, 0]}   # the cable leaves the back end, leaning back
anchors: [[0.70, 0.0, 1.80], [0.60, 0.30, 1.80], [0.60, -0.30, 1.80]]
