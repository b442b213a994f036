# expect 4:20: delivery_window must be a list
- id: J1
  pickup: post
  delivery_window: "09:00"
  delivery: kitchen
