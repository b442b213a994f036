# A night patrol: one robot visits checkpoints on every floor, round after round.
# A cleaner works late on level 1; the audit lists every checkpoint's visits and gaps.
name: night_patrol
description: one robot patrols three floors at night
building: ../../buildings/robobench
seed: 11
start: "22:00"
duration: "02:00"
robots:
  count: 1
  names: [ariadne-1]
  start: [charger]
people_per_floor: 1
patrol:
  checkpoints: [post, C2-T14, C1-T15, C2-T24, C3-T35]
  rounds: 3
  every: "00:40"
