# arm joints as one string
# expect: robots.master.model
# expect: arms.rarm.joints: expected a non-empty list of names
# file: robot.yaml
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
