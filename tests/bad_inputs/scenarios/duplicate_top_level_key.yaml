# two tool: blocks, PyYAML kept the last
# expect: tool: expected each key at most once
# expect: again at line
extends: ../../../scenarios/balancer/workcell.yaml
tool:
  mass: 1.0
tool:
  mass: 2.0
