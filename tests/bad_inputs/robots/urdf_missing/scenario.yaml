# the URDF robot.yaml names is not there
# expect: robots.master.model
# expect: urdf.gripper: expected an existing URDF file
# expect: not found
# file: robot.yaml
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
