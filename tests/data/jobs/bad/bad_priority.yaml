# expect 5:13: priority must be an integer
- id: J1
  pickup: post
  delivery: kitchen
  priority: high
