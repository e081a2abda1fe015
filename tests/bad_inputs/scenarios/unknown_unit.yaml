# furlongs are not SI
# expect: cable.omega
# expect: '<number> mm'
extends: ../../../scenarios/balancer/workcell.yaml
cable: {omega: "1.6 furlongs"}
