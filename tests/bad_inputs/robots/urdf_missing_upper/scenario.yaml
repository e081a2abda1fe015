# no upper limit
# expect: robots.master.model
# expect: joint CHEST_JOINT0 <limit> upper
# expect: a number [rad]
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
