# a gadget whose type is null
# expect: gadget.type
# expect: a non-empty string
extends: ../../../scenarios/balancer/workcell.yaml
gadget: {type: null}
