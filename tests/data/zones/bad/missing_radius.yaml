# error: 3:5: a semicircle zone needs 'radius_m'
zones:
  - name: a
    type: protection
    shape: semicircle
