# a joint placed at NaN
# expect: robots.master.model
# expect: <origin> xyz
# expect: 3 finite numbers
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
