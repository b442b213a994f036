# 4:1: unknown scenario key 'robts'; did you mean 'robots'?
building: ../../../../buildings/robobench
duration: "01:00"
robts: {count: 2}
