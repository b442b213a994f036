# 4:18: unknown parameter type 'integer'
name: bad_param_type
parameters:
  rounds: {type: integer, default: 1}
tree: {type: report, message: hi}
