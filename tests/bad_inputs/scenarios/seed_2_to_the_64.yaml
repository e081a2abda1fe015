# a seed OMPL cannot take
# expect: planner.seed
# expect: < 4294967296
# expect: 18446744073709551616
extends: ../../../scenarios/balancer/workcell.yaml
planner: {seed: 18446744073709551616}
