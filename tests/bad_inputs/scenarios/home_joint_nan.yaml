# a NaN joint angle
# expect: robots.master.home.LARM_JOINT0
# expect: an angle
extends: ../../../scenarios/balancer/workcell.yaml
robots: {master: {home: {LARM_JOINT0: .nan}}}
