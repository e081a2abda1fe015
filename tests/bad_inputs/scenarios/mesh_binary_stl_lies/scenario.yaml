# a binary STL claiming 10^8 triangles in 184 bytes
# expect: tool.stl
# expect: a mesh file (STL, OBJ, DAE)
# file: tool.stl
extends: ../../../../scenarios/balancer/workcell.yaml
tool:
  shapes:
    - {shape: mesh, file: tool.stl}
