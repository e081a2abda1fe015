# 2024-13-45 is a YAML timestamp that cannot exist
# expect: valid YAML values
# expect: month must be in 1..12
extends: ../../../scenarios/balancer/workcell.yaml
description: 2024-13-45
