# anchor: up high
# expect: gadget.anchor
# expect: a list of 3 numbers
extends: ../../../scenarios/balancer/workcell.yaml
gadget: {anchor: "up high"}
