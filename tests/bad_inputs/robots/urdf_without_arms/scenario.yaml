# a URDF of the torso only
# expect: robots.master.model
# expect: arms.rarm.joints[0]: expected a moving joint of robot.urdf
# expect: 'RARM_JOINT0'
# file: robot.yaml
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
