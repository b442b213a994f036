# 9:10: for_each items $who is a str, not a list
name: for_each_scalar
parameters:
  who: {type: str, default: post}
tree:
  type: for_each
  as: person
  child: {type: go_to, place: $person}
  items: $who
