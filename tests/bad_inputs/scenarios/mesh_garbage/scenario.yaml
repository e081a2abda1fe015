# random bytes as an STL
# expect: tool.stl
# expect: a mesh file (STL, OBJ, DAE)
# expect: Failed to determine STL
# file: tool.stl
extends: ../../../../scenarios/balancer/workcell.yaml
tool:
  shapes:
    - {shape: mesh, file: tool.stl}
