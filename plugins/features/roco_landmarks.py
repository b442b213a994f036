"""ROCO's landmarks and obstacles: from the records of the compiled kernels to objects.

:func:`plugins.features.roco_jit.scan_kernel` finds them on the final pass (``u`` along,
``v`` across, walls at ``v = slope * u + c``) and returns plain records; this module turns
them into robot-frame :class:`~executive.datatypes.Landmark` and
:class:`~executive.datatypes.Obstacle` objects. What the kernels detect:

- Runs of list entries behind a wall are recesses (door frames, niches, branches), in front
  of it bumps (protrusions, fire extinguishers); their edges are refined at point level.
- A bump must have a flat face and hang on the wall: a face that runs on, in scan order,
  into points deeper in the corridor is an object standing by the wall (a robot), not a bump.
- Points across the corridor in neighbouring bins without a wide gap are its end.
- Points between the walls (bumps excluded) are clustered into obstacles.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from executive.datatypes import Landmark, LandmarkType, Obstacle, ObstacleClass, ZoneState
from plugins.features.roco_jit import (
    K_BRANCH,
    K_DOOR,
    K_END,
    K_EXTINGUISHER,
    K_NICHE,
    K_PROTRUSION,
)

if TYPE_CHECKING:
    from plugins.features.corridor import ObstacleRules

_KINDS = {
    K_END: LandmarkType.END_OF_CORRIDOR,
    K_DOOR: LandmarkType.DOOR,
    K_NICHE: LandmarkType.NICHE,
    K_BRANCH: LandmarkType.BRANCH,
    K_PROTRUSION: LandmarkType.PROTRUSION,
    K_EXTINGUISHER: LandmarkType.FIRE_EXTINGUISHER,
}
_SIDES = (None, "left", "right")
_CLASSES = (ObstacleClass.PERSON, ObstacleClass.ROBOT, ObstacleClass.UNKNOWN)


def landmarks_of(records: np.ndarray, theta: float) -> tuple[Landmark, ...]:
    """Landmarks in the robot frame from the records ``(kind, u, v, extent, side, depth)``."""
    if not len(records):
        return ()
    c, s = math.cos(theta), math.sin(theta)
    out = []
    for kind, u, v, extent, side, depth in records.tolist():
        out.append(Landmark(type=_KINDS[int(kind)], x_m=u * c - v * s, y_m=u * s + v * c,
                            extent_m=extent, side=_SIDES[int(side)], depth_m=depth))
    return tuple(out)


def obstacles_of(rows: np.ndarray, theta: float, rules: ObstacleRules) -> tuple[Obstacle, ...]:
    """Obstacles in the robot frame from the rows of :func:`obstacles` (pass frame)."""
    if not len(rows):
        return ()
    c, s = math.cos(theta), math.sin(theta)
    out = []
    for cu, cv, extent, cls, tu, tv, near in rows.tolist():
        zone = (
            ZoneState.PROTECTION if near <= rules.protection_m
            else ZoneState.WARNING if near <= rules.warning_m
            else ZoneState.FREE
        )
        out.append(Obstacle(
            x_m=cu * c - cv * s, y_m=cu * s + cv * c, extent_m=extent, cls=_CLASSES[int(cls)],
            alternate_orientation_rad=math.atan2(tu * s + tv * c, tu * c - tv * s),
            implied_zone=zone,
        ))
    return tuple(out)
