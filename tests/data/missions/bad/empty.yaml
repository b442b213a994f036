# 1:1: mission file is empty
