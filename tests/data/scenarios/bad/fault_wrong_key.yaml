# 5:38: fault door_jammed has no key 'elevator'
building: ../../../../buildings/robobench
duration: "01:00"
faults:
  - {at: "00:10", kind: door_jammed, elevator: 30}
