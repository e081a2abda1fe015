# a continuous joint (two coordinates in Pinocchio)
# expect: robots.master.model
# expect: joint CHEST_JOINT0 type
# expect: one of revolute, prismatic, fixed
# expect: 'continuous'
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
