# Table I, task iv (goals 4, 2, 1) with a 10 cm cube on the table's centre: the
# obstacle variant of the assisted-handovers issue (14). The cube sits where the
# hands meet for a handover and the cable crosses the table.
extends: workcell.yaml
name: task_iv_cube
workcell:
  obstacles:
  - name: cube
    shape: box
    size: [0.1, 0.1, 0.1]
    pose:
      xyz: [0.525, 0.0, 0.965]
      rpy: [0, 0, 0]
task:
  goals: [goal4, goal2, goal1]
