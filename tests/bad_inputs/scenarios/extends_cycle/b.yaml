extends: scenario.yaml
