# a billion laughs in robot.yaml
# expect: robots.master.model
# expect: at most 100000 values
# file: robot.yaml
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
