# XML whose root is not <robot>
# expect: robots.master.model
# expect: root element: expected <robot>
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
