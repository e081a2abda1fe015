# a future format
# expect: schema_version
# expect: one of 1
extends: ../../../scenarios/balancer/workcell.yaml
schema_version: 2
