# 6:13: go_to needs parameter 'place'
name: no_place
tree:
  type: sequence
  children:
    - type: go_to
      timeout_s: 10
