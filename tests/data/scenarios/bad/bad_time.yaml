# 4:8: start: time '25:99' is neither HH:MM nor seconds from the start of the day
building: ../../../../buildings/robobench
duration: "01:00"
start: "25:99"
