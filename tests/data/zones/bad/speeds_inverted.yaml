# error: 8:20: 'max_speed_mps' is below 'min_speed_mps'
zones:
  - name: a
    type: protection
    shape: semicircle
    radius_m: 0.5
    min_speed_mps: 1.0
    max_speed_mps: 0.5
