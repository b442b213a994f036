# 5:9: include cycle: include_cycle.yaml -> include_cycle_b.yaml -> include_cycle.yaml
name: include_cycle
tree:
  type: include
  file: include_cycle_b.yaml
