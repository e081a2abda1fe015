# Table I, task ii: goals 3, 2, 5 (Sanchez et al. 2020). With the mid-table regrasp spot.
extends: workcell.yaml
name: task_ii_mid_spot
task:
  goals: [goal3, goal2, goal5]
