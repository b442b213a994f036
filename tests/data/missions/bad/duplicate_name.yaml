# 10:13: duplicate node name 'hello' (first on line 7)
name: duplicates
tree:
  type: sequence
  children:
    - type: report
      name: hello
      message: a
    - type: report
      name: hello
      message: b
