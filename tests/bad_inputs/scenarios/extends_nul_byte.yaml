# a NUL byte in a path
# expect: extends: expected a file path
extends: "base\0.yaml"
