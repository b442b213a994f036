# 5:5: fault elevator_stuck needs 'elevator'
building: ../../../../buildings/robobench
duration: "01:00"
faults:
  - {at: "00:10", kind: elevator_stuck}
