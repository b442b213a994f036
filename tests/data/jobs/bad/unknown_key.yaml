# expect 3:3: unknown job key 'pikup'
- id: J1
  pikup: post
  delivery: kitchen
