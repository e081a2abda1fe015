# a home pose with the left upper arm turned back into the chest
# expect: robots.master.home
# expect: a home pose free of collisions
# expect: master/CHEST <-> master/LARM_J1
extends: ../../../scenarios/balancer/workcell.yaml
robots: {master: {home: {LARM_JOINT0: 60 deg}}}
