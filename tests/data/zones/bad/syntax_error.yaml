# error: 4:21: invalid YAML: mapping values are not allowed here
zones:
  - name: a
    type: protection: x
