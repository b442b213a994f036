# A fault storm: everything that can go wrong does, within two hours.
# Every fault must end recovered or as a failed job with its reason; no job may be lost.
name: fault_storm
description: three robots, a busy morning, and every kind of fault
building: ../../buildings/robobench
seed: 3
start: "08:20"
duration: "02:00"
robots:
  count: 3
  names: [ariadne-1, ariadne-2, ariadne-3]
  start: [charger, post, kitchen]
people_per_floor: 4
jobs: [jobs/morning_mail.yaml]
on_demand:
  - name: coffee
    pickup: kitchen
    deliver_to: [C1-T12, C1-T14, C2-T12, C2-T24]
    every: "00:15"
    from: "08:30"
    until: "09:45"
    window: "00:30"
faults:
  - {at: "08:40", kind: elevator_stuck, elevator: 30, duration: "00:15"}
  - {at: "08:45", kind: door_jammed, door: 3, duration: "00:20"}
  - {at: "08:50", kind: scanner_silent, robot: ariadne-2, laser: front, duration: "00:03"}
  - {at: "09:00", kind: corridor_blocked, corridor: 1, along_m: 3.0, by: trolley, duration: "00:10"}
  - {at: "09:05", kind: scanner_noisy, robot: ariadne-1, noise_m: 0.2, duration: "00:10"}
  - {at: "09:10", kind: elevator_out_of_service, elevator: 31, duration: "00:20"}
  - {at: "09:15", kind: battery_drained, robot: ariadne-3, to: 0.1}
  - {at: "09:20", kind: corridor_blocked, corridor: 3, along_m: 5.0, by: person, duration: "00:05"}
  - {at: "09:30", kind: robot_dies, robot: ariadne-1}
