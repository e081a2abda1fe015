# an SRDF that disables a pair with a link the URDF does not have
# expect: robots.master.model
# expect: disable_collisions[7] link2
# expect: the name of a link of the URDF
# file: robot.srdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
