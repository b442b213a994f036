# Afternoon mail: the second round from the post room.
- {id: mail-pm-1, pickup: post, delivery: "Lange, Emma", pickup_window: ["14:00", "15:00"], delivery_window: ["14:00", "15:30"], payload_kg: 0.4, source: schedule}
- {id: mail-pm-2, pickup: post, delivery: C1-T13, pickup_window: ["14:00", "15:00"], delivery_window: ["14:00", "15:30"], payload_kg: 0.8, source: schedule}
- {id: mail-pm-3, pickup: post, delivery: "Zimmermann, Finn", pickup_window: ["14:00", "15:00"], delivery_window: ["14:00", "15:30"], payload_kg: 0.3, source: schedule}
- {id: mail-pm-4, pickup: post, delivery: "Richter, Paul", pickup_window: ["14:00", "15:00"], delivery_window: ["14:00", "16:00"], payload_kg: 1.5, source: schedule}
- {id: mail-pm-5, pickup: post, delivery: "Schumacher, Hannah", pickup_window: ["14:00", "15:00"], delivery_window: ["14:00", "16:00"], payload_kg: 0.2, source: schedule}
