# an unquoted date is not a string
# expect: name: expected a non-empty string
extends: ../../../scenarios/balancer/workcell.yaml
name: 2024-01-01
