# limits the wrong way round
# expect: robots.master.model
# expect: joint CHEST_JOINT0 <limit>
# expect: lower <= upper
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
