# expect 2:1: expected a list of jobs
id: J1
pickup: post
