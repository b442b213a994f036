# 5:5: on_demand stream is missing 'deliver_to', 'every'
building: ../../../../buildings/robobench
duration: "01:00"
on_demand:
  - {name: coffee, pickup: kitchen, from: "09:00", until: "10:00"}
