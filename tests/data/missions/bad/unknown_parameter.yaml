# 5:3: unknown parameter 'timeout' for go_to; did you mean 'timeout_s'
name: unknown_param
tree:
  type: go_to
  timeout: 10
  place: post
