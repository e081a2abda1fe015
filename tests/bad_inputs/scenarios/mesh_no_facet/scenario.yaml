# an ASCII STL with no facet
# expect: tool.stl
# expect: a mesh file (STL, OBJ, DAE)
# file: tool.stl
extends: ../../../../scenarios/balancer/workcell.yaml
tool:
  shapes:
    - {shape: mesh, file: tool.stl}
