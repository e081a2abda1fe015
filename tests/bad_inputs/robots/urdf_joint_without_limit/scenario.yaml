# a revolute joint with no <limit>
# expect: robots.master.model
# expect: joint CHEST_JOINT0 <limit>
# expect: no <limit>
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
