# the bad value is in the file extended
# expect: cable.radius
# expect: a length [m]
# file: base.yaml
name: child
extends: base.yaml
