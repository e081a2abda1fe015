# ../suction_handover.yaml with the pulley's motor running while the robots move
# (winding: concurrent) instead of the paper's stop-and-wind.
extends: ../suction_handover.yaml
name: suction_handover-concurrent
gadget:
  winding: concurrent
