# 6:14: go_to timeout_s: expected float, got str
name: wrong_type
tree:
  type: go_to
  place: post
  timeout_s: soon
