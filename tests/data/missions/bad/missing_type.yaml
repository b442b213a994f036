# 6:7: tree node has no 'type:'
name: no_type
tree:
  type: sequence
  children:
    - place: post
