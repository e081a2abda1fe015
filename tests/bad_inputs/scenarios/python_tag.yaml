# a tag that would run code with an unsafe loader
# expect: valid YAML
# expect: could not determine a constructor
extends: ../../../scenarios/balancer/workcell.yaml
description: !!python/object/apply:os.system ["echo pwned"]
