# 2:1: mission has no 'tree:'
name: no_tree
description: nothing to do
