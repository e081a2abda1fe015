# gadget: 5
# expect: gadget
# expect: a mapping with keys type
extends: ../../../scenarios/balancer/workcell.yaml
gadget: 5
