# a flow list never closed
# expect: valid YAML (line
extends: ../../../scenarios/balancer/workcell.yaml
task: {goals: [goal1, goal2}
