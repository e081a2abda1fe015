# gadget: null
# expect: gadget
# expect: a mapping with keys type
extends: ../../../scenarios/balancer/workcell.yaml
gadget: null
