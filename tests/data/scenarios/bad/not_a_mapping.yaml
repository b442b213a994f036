# 2:1: scenario must be a mapping
- building: x
