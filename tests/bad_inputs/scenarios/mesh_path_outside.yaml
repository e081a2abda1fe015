# a mesh file outside the tree
# expect: tool.shapes[0].file: expected a path inside
# expect: /etc/passwd
extends: ../../../scenarios/balancer/workcell.yaml
tool:
  shapes:
    - {shape: mesh, file: /etc/passwd}
