# error: 8:14: 'x_max_m' must be greater than 'x_min_m'
zones:
  - name: a
    type: protection
    shape: rectangle
    x_min_m: 1.0
    y_min_m: -0.5
    x_max_m: 0.5
    y_max_m: 0.5
