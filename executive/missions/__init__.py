"""Missions: YAML behaviour trees, their loader, the behaviour registry, tree building,
BehaviorTree.CPP interchange and schedules.

- :mod:`executive.missions.model`: the parsed mission (parameters, tree nodes, locations);
- :mod:`executive.missions.loader`: safe YAML loading with every problem as
  ``FILE:LINE:COL: message``;
- :mod:`executive.missions.registry`: leaf behaviour types from the plugin catalog;
- :mod:`executive.missions.behaviour`: the base classes built-in and third-party leaf
  behaviours derive from;
- :mod:`executive.missions.build`: mission -> py_trees tree;
- :mod:`executive.missions.schedules`: the schedule format.
"""

from __future__ import annotations
