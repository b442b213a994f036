# One job across a junction: the post room (corridor 1) to C2-T12 (corridor 0).
- {id: X1, pickup: post, delivery: C2-T12, pickup_window: ["08:00", "08:30"]}
