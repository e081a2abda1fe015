# an alias as a key
# expect: plain string keys
# expect: an alias as a key
extends: ../../../scenarios/balancer/workcell.yaml
x-k: &k name
*k : task_x
