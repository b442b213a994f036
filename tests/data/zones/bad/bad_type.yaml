# error: 4:11: 'type' must be 'warning' or 'protection'
zones:
  - name: a
    type: danger
    shape: semicircle
    radius_m: 1.0
