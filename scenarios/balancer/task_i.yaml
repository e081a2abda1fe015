# Table I, task i: goals 1, 4, 3.
extends: workcell.yaml
name: task_i
task:
  goals: [goal1, goal4, goal3]
