# robot.yaml points at a URDF elsewhere
# expect: robots.master.model
# expect: urdf.gripper: expected a file inside the model folder
# file: robot.yaml
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
