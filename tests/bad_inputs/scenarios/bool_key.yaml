# YAML 1.1 reads `on:` as the key True
# expect: string keys
# expect: the bool 'on'
extends: ../../../scenarios/balancer/workcell.yaml
robots:
  master:
    on: true
