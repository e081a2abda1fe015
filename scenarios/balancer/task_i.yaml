# Table I, task i: goals 1, 4, 3 (Sanchez et al. 2020).
extends: workcell.yaml
name: task_i
task:
  goals: [goal1, goal4, goal3]
