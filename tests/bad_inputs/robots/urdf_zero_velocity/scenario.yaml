# a joint that may not move
# expect: robots.master.model
# expect: <limit> velocity
# expect: a number > 0
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
