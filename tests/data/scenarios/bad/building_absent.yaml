# 2:11: building 'no/such/place' does not exist
building: no/such/place
duration: "01:00"
