# 5:9: wait_until time: '25:00' is not a time of day HH:MM
name: bad_time
tree:
  type: wait_until
  time: "25:00"
