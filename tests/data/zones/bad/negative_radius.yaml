# error: 6:15: 'radius_m' must be positive
zones:
  - name: a
    type: protection
    shape: semicircle
    radius_m: -1
