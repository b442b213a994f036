# 5:9: included mission file 'nowhere.yaml' does not exist
name: include_missing
tree:
  type: include
  file: nowhere.yaml
