# 5:13: retry attempts must be an integer >= 1, got 0
name: bad_retry
tree:
  type: retry
  attempts: 0
  child: {type: report, message: hi}
