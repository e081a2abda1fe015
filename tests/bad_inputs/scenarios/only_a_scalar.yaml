# a plain string
# expect: a YAML mapping at the top level
# expect: str
just some words
