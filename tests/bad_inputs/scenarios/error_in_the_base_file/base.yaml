extends: ../../../../scenarios/balancer/workcell.yaml
cable: {radius: big}
