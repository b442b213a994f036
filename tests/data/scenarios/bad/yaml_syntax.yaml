# 5:1: YAML syntax error
building: ../../../../buildings/robobench
duration: "01:00
seed: 1
