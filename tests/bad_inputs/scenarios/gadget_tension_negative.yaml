# tension -5 N
# expect: gadget.tension
# expect: > 0
extends: ../../../scenarios/balancer/workcell.yaml
gadget: {tension: -5}
