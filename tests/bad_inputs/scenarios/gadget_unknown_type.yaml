# a gadget no plugin provides
# expect: gadget.type
# expect: unknown gadget 'spring9'
# expect: balancer
# expect: pulley
extends: ../../../scenarios/balancer/workcell.yaml
gadget: {type: spring9}
