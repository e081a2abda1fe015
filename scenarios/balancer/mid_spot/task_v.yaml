# Table I, task v: goals 5, 1, 2 (Sanchez et al. 2020). With the mid-table regrasp spot.
extends: workcell.yaml
name: task_v_mid_spot
task:
  goals: [goal5, goal1, goal2]
