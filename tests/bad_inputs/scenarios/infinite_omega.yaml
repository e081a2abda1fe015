# an infinite length
# expect: cable.omega
# expect: a length [m]
extends: ../../../scenarios/balancer/workcell.yaml
cable: {omega: .inf}
