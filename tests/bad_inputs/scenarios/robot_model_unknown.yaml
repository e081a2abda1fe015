# no such model
# expect: robots.master.model
# expect: available: nextage
extends: ../../../scenarios/balancer/workcell.yaml
robots: {master: {model: pr2}}
