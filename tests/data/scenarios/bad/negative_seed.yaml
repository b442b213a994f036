# 4:7: seed -3 is outside [0, inf]
building: ../../../../buildings/robobench
duration: "01:00"
seed: -3
