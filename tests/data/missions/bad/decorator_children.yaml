# 6:5: inverter takes one 'child:' (a mapping), not a list
name: dec_children
tree:
  type: inverter
  child:
    - {type: report, message: a}
