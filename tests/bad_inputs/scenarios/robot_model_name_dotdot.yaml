# '..' is not a model name
# expect: robots.master.model: expected a robot model name
extends: ../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ..}}
