# Valid file whose jobs partly cannot be planned: each must come back with a reason.
- id: ok
  pickup: post
  delivery: C3-T39
  pickup_window: ["09:00", "10:00"]
  delivery_window: ["09:00", "11:00"]
- id: nowhere
  pickup: post
  delivery: Atlantis
- id: tight
  pickup: C2-T11
  delivery: C3-T39
  pickup_window: ["09:00", "09:00"]
  delivery_window: ["09:00", "09:01"]
- id: heavy
  pickup: post
  delivery: kitchen
  payload_kg: 250
