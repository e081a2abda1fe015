# a seed that is not an integer
# expect: planner.seed
# expect: an integer
extends: ../../../scenarios/balancer/workcell.yaml
planner: {seed: 1.5}
