# a folder with a URDF only
# expect: robots.master.model
# expect: no robot.yaml
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
