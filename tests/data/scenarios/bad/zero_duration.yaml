# 3:11: duration must be longer than 0 s
building: ../../../../buildings/robobench
duration: "00:00"
