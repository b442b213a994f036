# 5:3: sequence has no children
name: empty
tree:
  type: sequence
  children: []
