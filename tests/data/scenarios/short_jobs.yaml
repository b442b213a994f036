# One job along one corridor: the post room to its neighbour.
- {id: S1, pickup: post, delivery: C1-T12, pickup_window: ["08:00", "08:30"], delivery_window: ["08:00", "08:40"]}
