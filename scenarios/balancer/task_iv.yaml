# Table I, task iv: goals 4, 2, 1 (Sanchez et al. 2020).
extends: workcell.yaml
name: task_iv
task:
  goals: [goal4, goal2, goal1]
