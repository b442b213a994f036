# A short run for the executive tests: one robot, one job, ten minutes.
name: short
building: ../../../buildings/robobench
seed: 1
start: "08:00"
duration: "00:06"
robots: {count: 1, names: [ariadne-1], start: [post]}
people_per_floor: 1
jobs: [short_jobs.yaml]
