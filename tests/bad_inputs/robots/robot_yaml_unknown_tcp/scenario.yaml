# a TCP link the URDF lacks
# expect: robots.master.model
# expect: arms.rarm.tcp: expected a link of robot.urdf
# expect: 'right_tool0'
# file: robot.yaml
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
