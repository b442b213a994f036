# 3:1: unknown mission key 'paramters'
name: typo
paramters: {}
tree: {type: report, message: hi}
