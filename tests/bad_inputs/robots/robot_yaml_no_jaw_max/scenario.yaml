# a gripper without its opening
# expect: robots.master.model
# expect: gripper.jaw_max: expected the gripper's full opening
# file: robot.yaml
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
