# two YAML documents in one file
# expect: valid YAML (line
# expect: expected a single document
extends: ../../../scenarios/balancer/workcell.yaml
---
name: second
