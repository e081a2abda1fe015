# Table I, task iv: goals 4, 2, 1 (Sanchez et al. 2020). With the mid-table regrasp spot.
extends: workcell.yaml
name: task_iv_mid_spot
task:
  goals: [goal4, goal2, goal1]
