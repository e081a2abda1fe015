# an alias inside the node it names
# expect: no alias inside the node it names
# expect: *loop inside &loop
extends: ../../../scenarios/balancer/workcell.yaml
description: &loop [1, *loop]
