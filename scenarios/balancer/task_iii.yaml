# Table I, task iii: goals 2, 1, 3 (Sanchez et al. 2020).
extends: workcell.yaml
name: task_iii
task:
  goals: [goal2, goal1, goal3]
