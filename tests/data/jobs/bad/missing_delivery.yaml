# expect 2:3: job is missing 'delivery'
- id: J1
  pickup: post
