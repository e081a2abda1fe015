# no acceleration limit (the retiming needs one)
# expect: robots.master.model
# expect: joint CHEST_JOINT0 <limit> acceleration
# expect: rad/s^2
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
