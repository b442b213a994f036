# expect 4:18: pickup_window ends
- id: J1
  pickup: post
  pickup_window: ["10:00", "09:00"]
  delivery: kitchen
