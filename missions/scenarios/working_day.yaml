# The default scenario: a working day in the GMD-ROBOBENCH with three robots.
# Morning mail from the post room, coffee on demand from the kitchen, afternoon mail.
name: working_day
description: three robots, morning mail, coffee on demand, afternoon mail
building: ../../buildings/robobench
seed: 7
start: "08:15"
duration: "07:45"
scheduler: shortest-remain
scan_rate_hz: 16
robots:
  count: 3
  names: [ariadne-1, ariadne-2, ariadne-3]
  start: [charger, charger, charger]
  battery: [1.0, 0.8, 0.6]
people_per_floor: 3
jobs: [jobs/morning_mail.yaml, jobs/afternoon_mail.yaml]
on_demand:
  - name: coffee
    pickup: kitchen
    deliver_to: [C1-T12, C1-T14, C2-T12, C2-T17, C2-T24, C3-T12, C3-T22]
    every: "00:50"
    from: "09:30"
    until: "15:30"
    window: "00:30"
    payload_kg: 1.0
