# Table I, task ii: goals 3, 2, 5 (Sanchez et al. 2020).
extends: workcell.yaml
name: task_ii
task:
  goals: [goal3, goal2, goal5]
