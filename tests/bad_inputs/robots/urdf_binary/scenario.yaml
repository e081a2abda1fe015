# a binary file named robot.urdf
# expect: robots.master.model
# expect: file: expected a URDF (XML text)
# expect: a binary file
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
