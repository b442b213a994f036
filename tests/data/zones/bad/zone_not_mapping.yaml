# error: 3:5: a zone must be a mapping
zones:
  - just a string
