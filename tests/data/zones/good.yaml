# Zones of a robot that drives up to 1.2 m/s: the protection field grows with speed.
free_speed_limit_mps: 1.2
zones:
  - name: stop_slow
    type: protection
    shape: semicircle
    radius_m: 0.5
    max_speed_mps: 0.6
  - name: stop_fast
    type: protection
    shape: rectangle
    x_min_m: 0.0
    x_max_m: 1.5
    y_min_m: -0.4
    y_max_m: 0.4
    min_speed_mps: 0.6
  - name: slow_down
    type: warning
    shape: semicircle
    radius_m: 2.0
    centre_m: [0.1, 0.0]
    heading_deg: 0
    speed_limit_mps: 0.25
