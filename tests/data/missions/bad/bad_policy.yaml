# 5:11: unknown parallel policy 'success_on_most'
name: bad_policy
tree:
  type: parallel
  policy: success_on_most
  children:
    - {type: report, message: a}
    - {type: report, message: b}
