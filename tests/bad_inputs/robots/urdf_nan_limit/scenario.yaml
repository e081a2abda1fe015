# lower = nan
# expect: robots.master.model
# expect: joint CHEST_JOINT0 <limit> lower
# expect: 1 finite number
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
