# 6:12: battery 1.5 is outside [0.0, 1.0]
building: ../../../../buildings/robobench
duration: "01:00"
robots:
  count: 1
  battery: 1.5
