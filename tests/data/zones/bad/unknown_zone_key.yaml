# error: 3:5: unknown zone key 'radius'
zones:
  - radius: 0.5
    name: a
    type: warning
    shape: semicircle
    radius_m: 1
