# Table I, task i: goals 1, 4, 3 (Sanchez et al. 2020). With the mid-table regrasp spot.
extends: workcell.yaml
name: task_i_mid_spot
task:
  goals: [goal1, goal4, goal3]
