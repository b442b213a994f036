name: all_nodes
description: every node kind the BT.CPP export maps (round-trip fixture)
parameters:
  attempts: {type: int, default: 3, doc: dock attempts}
  laps: {type: int, default: 2}
  rooms: {type: "list[str]", default: ["C1-T21", "C1-T25"]}
  sizes: {type: "list[int]", default: [1, 2]}
tree:
  type: sequence
  name: everything
  children:
    - type: parallel
      name: both
      policy: success_on_one
      children:
        - type: announce
          message: hello
        - type: inverter
          child: {type: check_battery, name: low battery, min_fraction: 0.5}
    - type: parallel
      name: all of them
      children:
        - {type: announce, name: a1, message: one}
        - {type: announce, name: a2, message: two, duration_s: 1.5}
    - type: retry
      attempts: $attempts
      child: {type: dock, timeout_s: 60}
    - type: repeat
      times: $laps
      child: {type: report, name: lap, message: lap done, kind: incident}
    - type: until
      child: {type: check_battery, name: until charged, min_fraction: 0.9}
    - type: until
      name: until failure
      status: failure
      child: {type: check_battery, name: while charged, min_fraction: 0.1}
    - type: run_once
      child: {type: announce, name: once, message: only once}
    - type: timeout
      timeout_s: 2.5
      child: {type: wait_until, time: "22:00"}
    - type: selector
      name: reactive
      children:
        - {type: check_battery, name: ok}
        - {type: announce, name: fallback, message: low}
    - type: sequence
      name: reactive sequence
      memory: false
      children:
        - {type: announce, name: r1, message: r1}
    - type: for_each
      name: rooms
      items: $rooms
      as: room
      child: {type: go_to, name: to room, place: $room}
    - type: for_each
      name: literal rooms
      items: [a, b, c]
      as: letter
      child: {type: report, name: letter, message: $letter}
    - type: for_each
      name: sizes
      items: $sizes
      as: size
      child: {type: announce, name: size, message: size}
    - type: guard
      name: guarded
      condition: {type: check_battery, name: guard ok, min_fraction: 0.3}
      child: {type: patrol, name: patrol, waypoints: ["C1-T21"], rounds: 1, check_doors: false}
    - type: include
      name: recharge first
      file: ../../../../missions/recharge.yaml
      parameters: {min_fraction: 0.4}
    - type: announce
      name: bb
      message: $blackboard.payload
