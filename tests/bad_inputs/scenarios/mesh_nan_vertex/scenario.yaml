# an STL triangle with a NaN vertex
# expect: tool.stl
# expect: a vertex that is not a finite number
# file: tool.stl
extends: ../../../../scenarios/balancer/workcell.yaml
tool:
  shapes:
    - {shape: mesh, file: tool.stl}
