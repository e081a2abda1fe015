# root_link is not the URDF's root
# expect: robots.master.model
# expect: root_link: expected the root link of robot.urdf (one of: WAIST)
# expect: 'CHEST'
# file: robot.yaml
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
