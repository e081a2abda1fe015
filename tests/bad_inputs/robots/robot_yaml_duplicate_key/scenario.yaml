# root_link twice
# expect: robots.master.model
# expect: root_link: expected each key at most once
# file: robot.yaml
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
