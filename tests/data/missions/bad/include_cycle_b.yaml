# 5:9: include cycle: include_cycle_b.yaml -> include_cycle.yaml -> include_cycle_b.yaml
name: include_cycle_b
tree:
  type: include
  file: include_cycle.yaml
