# a joint whose parent link does not exist
# expect: robots.master.model
# expect: joint CHEST_JOINT0 <parent>
# expect: the name of a link
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
