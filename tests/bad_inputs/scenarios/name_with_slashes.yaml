# the default plan file would land elsewhere
# expect: name: expected a name without '/'
extends: ../../../scenarios/balancer/workcell.yaml
name: ../../elsewhere/evil
