# expect 2:3: a job must be a mapping
- just a string
