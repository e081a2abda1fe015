# an anchor at infinity
# expect: gadget.anchor
# expect: a list of 3 numbers
extends: ../../../scenarios/balancer/workcell.yaml
gadget: {anchor: [0.7, 0.0, .inf]}
