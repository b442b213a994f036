# 5:17: undefined blackboard key 'batery'
name: bad_bb
tree:
  type: check_battery
  min_fraction: $blackboard.batery
