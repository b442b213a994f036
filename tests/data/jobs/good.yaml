# Mail round of a morning in robobench.
- id: J1
  pickup: post
  delivery: "Müller, Anna"
  pickup_window: ["08:00", "08:30"]
  delivery_window: ["08:00", "09:00"]
  priority: 1
  payload_kg: 0.4
- id: J2
  pickup: C2-T12
  delivery: kitchen
  pickup_window: [30600, 32400]
  delivery_window: ["08:30", "10:00:30"]
  source: web
- id: 3
  pickup: C3-T39
  delivery: C1-T27
