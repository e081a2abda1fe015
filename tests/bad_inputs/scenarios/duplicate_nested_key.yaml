# cable.radius twice
# expect: cable.radius: expected each key at most once
extends: ../../../scenarios/balancer/workcell.yaml
cable:
  radius: 0.004
  omega: 0.3
  radius: 0.006
