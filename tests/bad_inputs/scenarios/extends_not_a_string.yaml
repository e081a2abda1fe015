# extends: a list
# expect: extends: expected a relative path
extends: [a.yaml, b.yaml]
