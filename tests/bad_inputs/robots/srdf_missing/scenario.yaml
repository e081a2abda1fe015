# robot.yaml names an SRDF that is not there
# expect: robots.master.model
# expect: srdf.gripper
# expect: an existing SRDF file
# file: robot.yaml
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
