# 2:1: a mission file must be a mapping
- type: go_to
  place: post
