# a list as a key
# expect: plain string keys
# expect: a list or mapping as a key
extends: ../../../scenarios/balancer/workcell.yaml
? [a, b]
: 1
