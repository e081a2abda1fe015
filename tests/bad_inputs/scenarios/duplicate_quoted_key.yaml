# name and 'name' are the same key
# expect: name: expected each key at most once
extends: ../../../scenarios/balancer/workcell.yaml
name: a
'name': b
