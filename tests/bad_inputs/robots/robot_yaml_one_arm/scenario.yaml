# a one-armed robot
# expect: robots.master.model
# expect: arms: expected a mapping with both arms
# file: robot.yaml
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
