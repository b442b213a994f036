# error: 2:1: unknown key 'zone'
zone: []
