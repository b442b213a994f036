# 4:15: scan_rate_hz 0 is outside [1.0, 100.0]
building: ../../../../buildings/robobench
duration: "01:00"
scan_rate_hz: 0
