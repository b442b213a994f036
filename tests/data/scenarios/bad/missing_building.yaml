# 2:1: scenario is missing 'building'
duration: "01:00"
seed: 1
