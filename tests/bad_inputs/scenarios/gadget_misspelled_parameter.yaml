# tenshun for tension
# expect: gadget.tenshun
# expect: a balancer parameter (one of: anchor, tension)
extends: ../../../scenarios/balancer/workcell.yaml
gadget: {tenshun: 10}
