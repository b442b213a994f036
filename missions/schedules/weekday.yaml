name: weekday
description: >
  A working day: mail at 09:00 and 14:00, coffee on demand, night patrol every two hours
  from 22:00 to 06:00, recharging at 07:00.
entries:
  - mission: ../mail_delivery.yaml
    at: "0 9,14 * * 1-5"
    parameters:
      recipients: ["C2-T12", "C2-T15", "C3-T11"]
  - mission: ../coffee_round.yaml
    on_demand: true
  - mission: ../night_patrol.yaml
    at: "0 22,0,2,4,6 * * *"
    parameters: {rounds: 1}
  - mission: ../recharge.yaml
    at: "0 7 * * 1-5"
