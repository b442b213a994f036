# expect 4:19: pickup_window: time '25:00' is past 24:00
- id: J1
  pickup: post
  pickup_window: ["25:00", "26:00"]
  delivery: kitchen
