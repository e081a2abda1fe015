# nothing in the file
# expect: a YAML mapping at the top level
# expect: NoneType
