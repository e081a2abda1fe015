# The screwdriver on a power cord, handled with the pulley: goals 1 and 2 of the
# benchmark. The pulley winds the cord in and pays it out as the tool moves. (With
# goal 3 as well, whose regrasp on the table needs the slider to swing round the
# tool, Alg. 1 finds no slider path with the pulley where it is: see
# docs/architecture.md.)
extends: workcell.yaml
name: power_cord
task:
  goals: [goal1, goal2]
