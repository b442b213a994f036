# 6:3: duplicate key 'message' (first on line 5)
name: dup_key
tree:
  type: report
  message: a
  message: b
