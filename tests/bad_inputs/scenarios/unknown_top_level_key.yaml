# a misspelled key
# expect: cabel
# expect: a known key at top level
extends: ../../../scenarios/balancer/workcell.yaml
cabel: {radius: 0.004}
