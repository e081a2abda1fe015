# a robot model path out of the tree
# expect: robots.master.model: expected a path inside
# expect: /usr/share/robot.urdf
extends: ../../../scenarios/balancer/workcell.yaml
robots: {master: {model: /usr/share/robot.urdf}}
