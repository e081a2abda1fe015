# extends a file that does not exist
# expect: extends: expected an existing file
# expect: not found
extends: no_such_base.yaml
