# a link no joint attaches
# expect: robots.master.model
# expect: links: expected one tree of links
# expect: 2 roots
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
