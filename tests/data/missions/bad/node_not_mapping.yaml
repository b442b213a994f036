# 6:7: a tree node must be a mapping with a 'type:'
name: scalar_node
tree:
  type: sequence
  children:
    - go_to
