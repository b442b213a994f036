# expect 5:15: payload_kg must be a number
- id: J1
  pickup: post
  delivery: kitchen
  payload_kg: heavy
