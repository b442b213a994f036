# Morning mail: collected at the post room (C1-T11) and delivered to persons and offices.
- {id: mail-am-1, pickup: post, delivery: "Müller, Anna", pickup_window: ["08:30", "09:30"], delivery_window: ["08:30", "10:00"], payload_kg: 0.4, source: schedule}
- {id: mail-am-2, pickup: post, delivery: "Bauer, Erik", pickup_window: ["08:30", "09:30"], delivery_window: ["08:30", "10:00"], payload_kg: 1.2, source: schedule}
- {id: mail-am-3, pickup: post, delivery: C2-T16, pickup_window: ["08:30", "09:30"], delivery_window: ["08:30", "10:00"], payload_kg: 0.3, source: schedule}
- {id: mail-am-4, pickup: post, delivery: "Haas, Anna", pickup_window: ["08:30", "09:30"], delivery_window: ["08:30", "10:00"], payload_kg: 0.5, source: schedule}
- {id: mail-am-5, pickup: post, delivery: "Haas, Jonas", pickup_window: ["08:30", "09:30"], delivery_window: ["08:30", "10:30"], payload_kg: 0.2, source: schedule}
- {id: mail-am-6, pickup: post, delivery: "Herrmann, Sophie", pickup_window: ["08:30", "09:30"], delivery_window: ["08:30", "10:30"], payload_kg: 2.0, source: schedule}
- {id: mail-am-7, pickup: post, delivery: "Krämer, Mia", pickup_window: ["08:30", "09:30"], delivery_window: ["08:30", "10:30"], payload_kg: 0.6, source: schedule}
