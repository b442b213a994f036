# 8:14: go_to timeout_s expects float, but $who is a str
name: ref_type
parameters:
  who: {type: str, default: post}
tree:
  type: go_to
  place: $who
  timeout_s: $who
