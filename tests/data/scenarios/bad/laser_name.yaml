# 5:59: laser must be front, rear or both
building: ../../../../buildings/robobench
duration: "01:00"
faults:
  - {at: "00:10", kind: scanner_silent, robot: r1, laser: top}
