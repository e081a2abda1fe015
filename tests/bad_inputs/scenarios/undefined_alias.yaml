# an alias with no anchor
# expect: an alias after its anchor
# expect: *nowhere
extends: ../../../scenarios/balancer/workcell.yaml
cable: {radius: *nowhere}
