# error: 5:12: 'shape' must be 'semicircle' or 'rectangle'
zones:
  - name: a
    type: warning
    shape: circle
    radius_m: 1.0
