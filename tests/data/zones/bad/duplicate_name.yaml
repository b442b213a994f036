# error: 8:11: duplicate zone name 'a'
zones:
  - name: a
    type: protection
    shape: semicircle
    radius_m: 0.5
  - type: warning
    name: a
    shape: semicircle
    radius_m: 1.5
