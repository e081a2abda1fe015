# Twelve goals in one task on the Table I workcell (goals 1, 4, 3, 2, 5, 1, 4, 3, 2,
# 5, 1, 4): the tool crosses the table by handovers six times. The speed issue's
# scaling figure (12 goals against 3) and the assisted-handovers issue's agreement
# check (the planner's success must pass the validator) run on it.
extends: workcell.yaml
name: long_task
task:
  goals: [goal1, goal4, goal3, goal2, goal5, goal1, goal4, goal3, goal2, goal5, goal1, goal4]
