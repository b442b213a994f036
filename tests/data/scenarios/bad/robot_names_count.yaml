# 6:10: 2 robot names for a count of 3
building: ../../../../buildings/robobench
duration: "01:00"
robots:
  count: 3
  names: [a, b]
