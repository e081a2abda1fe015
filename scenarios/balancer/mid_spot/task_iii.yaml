# Table I, task iii: goals 2, 1, 3 (Sanchez et al. 2020). With the mid-table regrasp spot.
extends: workcell.yaml
name: task_iii_mid_spot
task:
  goals: [goal2, goal1, goal3]
