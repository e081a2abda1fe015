# an empty STL
# expect: tool.stl
# expect: File is empty
# file: tool.stl
extends: ../../../../scenarios/balancer/workcell.yaml
tool:
  shapes:
    - {shape: mesh, file: tool.stl}
