"""ROCO's landmarks and obstacles: from the records of the compiled kernels to objects.

:func:`plugins.features.roco_jit.features_kernel` finds them on the final pass (``u``
along, ``v`` across, walls at ``v = slope * u + c``), turns them into the robot frame and
packs them as rows of one flat vector; this module builds the
:class:`~executive.datatypes.Landmark` and :class:`~executive.datatypes.Obstacle` objects
from the rows (read once with ``tolist``: plain floats, no per-row numpy). What the kernels
detect:

- Runs of list entries behind a wall are recesses (door frames, niches, branches), in front
  of it bumps (protrusions, fire extinguishers); their edges are refined at point level.
- A bump must have a flat face and hang on the wall: a face that runs on, in scan order,
  into points deeper in the corridor is an object standing by the wall (a robot), not a bump.
- Points across the corridor in neighbouring bins without a wide gap are its end.
- Points between the walls (bumps excluded) are clustered into obstacles.

The objects are built by :func:`builder` (the instance dictionary filled in one step, no
per-field ``object.__setattr__`` of a frozen dataclass's ``__init__``: ~1.5 us less per
object): the same objects as the constructor's, field for field.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, TypeVar

from executive.datatypes import (
    Features,
    Landmark,
    LandmarkType,
    Obstacle,
    ObstacleClass,
    ZoneState,
)
from plugins.features.roco_layout import (
    K_BRANCH,
    K_DOOR,
    K_END,
    K_EXTINGUISHER,
    K_NICHE,
    K_PROTRUSION,
    LM_COLS,
    OB_COLS,
)

_KINDS: tuple[LandmarkType, ...] = tuple(
    kind for _, kind in sorted({
        K_END: LandmarkType.END_OF_CORRIDOR,
        K_DOOR: LandmarkType.DOOR,
        K_NICHE: LandmarkType.NICHE,
        K_BRANCH: LandmarkType.BRANCH,
        K_PROTRUSION: LandmarkType.PROTRUSION,
        K_EXTINGUISHER: LandmarkType.FIRE_EXTINGUISHER,
    }.items())
)
_SIDES = (None, "left", "right")

T = TypeVar("T")


def builder(cls: type[T]) -> Callable[[dict[str, Any]], T]:
    """A fast ``cls(**values)`` for a frozen dataclass whose ``values`` name every field.

    It fills the new instance's ``__dict__`` directly; that is the constructor's result only
    for a plain dataclass (generated ``__init__``, no ``__post_init__``, no slots, no
    ``InitVar``), so for any other class it falls back to the constructor, and so it does
    when ``values`` does not hold as many entries as the class has fields (a field added
    later with a default then still gets it).
    """
    plain = (
        dataclasses.is_dataclass(cls)
        and not hasattr(cls, "__post_init__")
        and "__slots__" not in cls.__dict__
        and all(f.init for f in dataclasses.fields(cls))
        and getattr(cls.__init__, "__qualname__", "") == f"{cls.__qualname__}.__init__"
        and set(cls.__dataclass_fields__) == {f.name for f in dataclasses.fields(cls)}
    )
    if not plain:
        return lambda values: cls(**values)
    new = object.__new__
    n_fields = len(dataclasses.fields(cls))

    def build(values: dict[str, Any]) -> T:
        if len(values) != n_fields:
            return cls(**values)
        obj = new(cls)
        obj.__dict__.update(values)
        return obj

    return build


_landmark = builder(Landmark)
_obstacle = builder(Obstacle)
new_features = builder(Features)
_CLASSES = (ObstacleClass.PERSON, ObstacleClass.ROBOT, ObstacleClass.UNKNOWN)
_ZONES = (ZoneState.FREE, ZoneState.WARNING, ZoneState.PROTECTION)


def landmarks_from(vals: list[float], start: int, count: int) -> tuple[Landmark, ...]:
    """``count`` landmarks from the rows ``(kind, x, y, extent, side, depth)`` at ``start``."""
    return tuple([
        _landmark({"type": _KINDS[int(vals[j])], "x_m": vals[j + 1], "y_m": vals[j + 2],
                   "extent_m": vals[j + 3], "side": _SIDES[int(vals[j + 4])],
                   "depth_m": vals[j + 5]})
        for j in range(start, start + LM_COLS * count, LM_COLS)
    ])


def obstacles_from(vals: list[float], start: int, count: int) -> tuple[Obstacle, ...]:
    """``count`` obstacles from the rows ``(x, y, extent, class, alternate, zone, right gap,
    left gap)``."""
    return tuple([
        _obstacle({"x_m": vals[j], "y_m": vals[j + 1], "extent_m": vals[j + 2],
                   "cls": _CLASSES[int(vals[j + 3])], "alternate_orientation_rad": vals[j + 4],
                   "implied_zone": _ZONES[int(vals[j + 5])],
                   "right_gap_m": vals[j + 6], "left_gap_m": vals[j + 7]})
        for j in range(start, start + OB_COLS * count, OB_COLS)
    ])
