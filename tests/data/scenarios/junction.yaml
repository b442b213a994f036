# One robot, one job that turns from one corridor into another (floor 0).
name: junction
building: ../../../buildings/robobench
seed: 1
start: "08:00"
duration: "00:08"
robots: {count: 1, names: [ariadne-1], start: [post]}
people_per_floor: 0
jobs: [junction_jobs.yaml]
