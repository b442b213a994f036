# expect 4:19: pickup_window: time '8h' is neither
- id: J1
  pickup: post
  pickup_window: [8h, "09:00"]
  delivery: kitchen
