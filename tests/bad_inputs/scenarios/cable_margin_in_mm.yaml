# a cable margin of 5 mm written as 5 (metres)
# expect: planner.clearance.cable
# expect: <= 0.1, got 5
extends: ../../../scenarios/balancer/workcell.yaml
planner: {clearance: {cable: 5}}
