# 5:1: YAML syntax error
name: broken
tree:
  type: [sequence
