# The screwdriver on a power cord, handled with the pulley: goal 1 of the benchmark
# (the pulley winds the cord in and pays it out as the tool moves; the cable
# model of the four-arm planner does not yet find a slider path on to goals 2
# and 3 with the pulley raised above the assistant's shoulder).
extends: workcell.yaml
name: power_cord
task:
  goals: [goal1]
