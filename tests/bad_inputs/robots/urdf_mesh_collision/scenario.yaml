# a collision mesh (robot meshes are not supported)
# expect: robots.master.model
# expect: collision geometry
# expect: robot meshes are not supported
# file: robot.urdf
extends: ../../../../scenarios/balancer/workcell.yaml
robots: {master: {model: ./}}
