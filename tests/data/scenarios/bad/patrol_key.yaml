# 6:3: unknown patrol key 'round'; did you mean 'rounds'?
building: ../../../../buildings/robobench
duration: "01:00"
patrol:
  checkpoints: [post]
  round: 2
