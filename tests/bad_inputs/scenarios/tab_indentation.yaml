# a tab where YAML wants spaces
# expect: valid YAML (line
# expect: found a tab character
extends: ../../../scenarios/balancer/workcell.yaml
cable:
  radius: 0.004
	omega: 0.3
