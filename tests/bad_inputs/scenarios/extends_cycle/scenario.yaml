# a extends b extends a
# expect: extends: expected no cycle
# expect: scenario.yaml -> b.yaml
# file: b.yaml
extends: b.yaml
