# a collision box of zero size
# expect: robots.master.model
# expect: collision <box> size
# expect: lengths > 0
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
