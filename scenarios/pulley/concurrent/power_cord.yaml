# ../power_cord.yaml with the pulley's motor running while the robots move
# (winding: concurrent) instead of the paper's stop-and-wind.
extends: ../power_cord.yaml
name: power_cord-concurrent
gadget:
  winding: concurrent
