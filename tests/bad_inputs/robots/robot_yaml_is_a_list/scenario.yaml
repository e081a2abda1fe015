# robot.yaml holds a list
# expect: robots.master.model
# expect: top level: expected a mapping with keys urdf, root_link, arms
# expect: a list
# file: robot.yaml
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
