# text that is not XML
# expect: robots.master.model
# expect: file: expected valid XML
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
