# no URDF for the end effector asked for
# expect: robots.master.model
# expect: urdf: expected an entry for the end effector 'gripper'
# file: robot.yaml
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
