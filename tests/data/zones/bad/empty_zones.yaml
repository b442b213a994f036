# error: 2:8: 'zones' must be a non-empty list of zones
zones: []
