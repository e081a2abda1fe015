# The benchmark workcell with the paper's second gadget: a motorized pulley held by
# the assistant's right hand (raised above its shoulder) instead of
# the balancer. The cable (a power cord here) leaves the pulley's outlet, runs through
# the slider in the assistant's left hand and on to the tool. The pulley does not
# pull: the plan winds the cable in or pays it out when its length and the length
# paid out differ by the threshold. World frame on the floor under the master; SI units.
# (the workcell with the middle regrasp spot these pulley scenarios were written on)
extends: ../balancer/mid_spot/workcell.yaml
name: pulley-workcell
description: Table I workcell with a hand-held motorized pulley.
robots:
  assistant:
    # the pulley hand raised: TCP at (0.90, 0.20, 1.60) m, its x axis (the outlet
    # side) up, so the cable comes down to the slider from above
    home: {RARM_JOINT0: -0.931, RARM_JOINT1: -1.653, RARM_JOINT2: -2.114,
           RARM_JOINT3: -1.768, RARM_JOINT4: 0.081, RARM_JOINT5: 2.708}
gadget:
  type: pulley
  hand: assistant.rarm
  outlet: [0.05, 0.0, 0.0]   # 5 cm above the TCP (hand x axis up)
  threshold: 0.02            # wind / unwind when the cable is 2 cm off
  speed: 0.1                 # cable speed of the motor [m/s]
  cable_length: 3.0
  min_on_reel: 0.2
