# 6:13: unknown behaviour type 'go_too'; did you mean 'go_to'
name: typo_type
tree:
  type: sequence
  children:
    - type: go_too
      place: post
