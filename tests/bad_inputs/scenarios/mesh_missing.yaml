# a mesh that does not exist
# expect: tool.shapes[0].file: expected an existing mesh file
extends: ../../../scenarios/balancer/workcell.yaml
tool:
  shapes:
    - {shape: mesh, file: nowhere.stl}
