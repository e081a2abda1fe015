# a pose named 1 (an integer key)
# expect: task.poses: expected string keys
# expect: int
extends: ../../../scenarios/balancer/workcell.yaml
task:
  poses:
    1: {xyz: [0.4, 0.0, 0.935]}
