# error: 7:5: 'x_min_m' does not apply to a semicircle zone
zones:
  - name: a
    type: protection
    shape: semicircle
    radius_m: 0.5
    x_min_m: 0.0
