# 7:10: undefined reference $destination; did you mean $destinations
name: undefined_ref
parameters:
  destinations: {type: "list[place]", default: [post]}
tree:
  type: go_to
  place: $destination
