# a duplicate in a flow mapping
# expect: gadget.tension: expected each key at most once
extends: ../../../scenarios/balancer/workcell.yaml
gadget: {type: balancer, anchor: [0.7, 0, 1.8], tension: 10, tension: 20}
