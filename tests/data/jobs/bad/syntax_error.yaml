# expect 4:11: YAML syntax error
- id: J1
  pickup: [post
  delivery: kitchen
