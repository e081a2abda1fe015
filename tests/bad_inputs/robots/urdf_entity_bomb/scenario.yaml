# XML entities that expand a billion times
# expect: robots.master.model
# expect: file: expected a URDF without <!DOCTYPE> or <!ENTITY>
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
