# ../suction_stack.yaml with the pulley's motor running while the robots move
# (winding: concurrent) instead of the paper's stop-and-wind.
extends: ../suction_stack.yaml
name: suction_stack-concurrent
gadget:
  winding: concurrent
