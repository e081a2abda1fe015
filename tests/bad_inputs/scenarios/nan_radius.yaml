# a NaN length
# expect: cable.radius
# expect: a length [m]
extends: ../../../scenarios/balancer/workcell.yaml
cable: {radius: .nan}
