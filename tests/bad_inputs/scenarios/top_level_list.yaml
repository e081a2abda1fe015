# a list, not a mapping
# expect: a YAML mapping at the top level
# expect: got list
- schema_version: 1
- name: x
