# expect 5:7: duplicate job id 'J1'
- id: J1
  pickup: post
  delivery: kitchen
- id: J1
  pickup: post
  delivery: kitchen
