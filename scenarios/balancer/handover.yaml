# The Table I workcell with one goal on the left of the table: the right hand picks the
# tool at the start (right side), the left hand must put it down at goal4, and no
# regrasp spot is reachable by both hands, so the tool is handed over in the air while
# the assistant's slider keeps the cable clear of the four hands.
extends: workcell.yaml
name: handover
task:
  goals: [goal4]
