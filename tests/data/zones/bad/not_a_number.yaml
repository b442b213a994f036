# error: 6:15: 'radius_m' must be a number
zones:
  - name: a
    type: protection
    shape: semicircle
    radius_m: far
