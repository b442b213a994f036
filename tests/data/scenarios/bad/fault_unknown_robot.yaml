# 5:44: no robot 'r9' in this scenario
building: ../../../../buildings/robobench
duration: "01:00"
faults:
  - {at: "00:10", kind: robot_dies, robot: r9}
