# 5:25: unknown fault kind 'elevator_stuk'; did you mean 'elevator_stuck'?
building: ../../../../buildings/robobench
duration: "01:00"
faults:
  - {at: "00:10", kind: elevator_stuk, elevator: 30}
