# 4:8: jobs file 'nope.yaml' does not exist
building: ../../../../buildings/robobench
duration: "01:00"
jobs: [nope.yaml]
