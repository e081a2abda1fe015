# a NaN home angle
# expect: robots.master.model
# expect: home.LARM_JOINT0: expected a finite number
# file: robot.yaml
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
