# planner.seed -1
# expect: planner.seed
# expect: >= 0
extends: ../../../scenarios/balancer/workcell.yaml
planner: {seed: -1}
