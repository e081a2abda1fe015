# Table I, task v: goals 5, 1, 2 (Sanchez et al. 2020).
extends: workcell.yaml
name: task_v
task:
  goals: [goal5, goal1, goal2]
