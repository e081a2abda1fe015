# a pulley held by the master
# expect: gadget.hand
# expect: assistant.larm
extends: ../../../scenarios/balancer/workcell.yaml
gadget: {type: pulley, hand: master.rarm}
