"""Counts and area of a building, as ``ariadne building show`` prints them.

Everything is counted from the model, nothing is hard-coded; no code ever appears here.
"""

from __future__ import annotations

from typing import Any

from executive.spatialdb.model import Building


def building_summary(building: Building) -> dict[str, Any]:
    """Counts of a building (see docs/spatial-database.md for each key).

    Integer keys: ``levels``, ``corridors`` (non-elevator), ``offices`` (rooms used as
    office), ``rooms`` (all ``<Office>`` entries), ``doors`` (elements 11-15),
    ``automatic_doors`` (13-15), ``elevators``, ``persons``, ``wall_elements``,
    ``door_signs``, ``chargers``; the number ``area_m2`` (corridors of types 0, 1 and 3 width
    × length plus rooms length × depth); ``name``; ``per_level``: a list of dicts with
    ``level``, ``z_m``, ``corridors``, ``offices``, ``automatic_doors``.
    """
    levels = building.levels
    per_level = [
        {"level": i, "z_m": z, "corridors": 0, "offices": 0, "automatic_doors": 0}
        for i, z in enumerate(levels)
    ]
    counts = dict.fromkeys(
        ("corridors", "offices", "rooms", "doors", "automatic_doors", "elevators",
         "wall_elements", "door_signs", "chargers"), 0
    )
    area = 0.0
    for c in building.corridors:
        level = per_level[building.level_of(c)] if per_level else None
        if c.is_elevator:
            counts["elevators"] += 1
        else:
            counts["corridors"] += 1
            if level is not None:
                level["corridors"] += 1
        if c.type in (0, 1, 3):
            area += c.width_m * c.length_m
        for office in c.offices:
            counts["rooms"] += 1
            area += office.length_m * office.depth_m
            if office.usage == "office":
                counts["offices"] += 1
                if level is not None:
                    level["offices"] += 1
        for wall in (c.right_wall, c.left_wall):
            counts["wall_elements"] += len(wall.elements)
            for e in wall.elements:
                t = e.type
                if 11 <= t <= 15:
                    counts["doors"] += 1
                    if t >= 13:
                        counts["automatic_doors"] += 1
                        if level is not None:
                            level["automatic_doors"] += 1
                elif 36 <= t <= 40:
                    counts["door_signs"] += 1
                elif t == 41:
                    counts["chargers"] += 1
    return {
        "name": building.name,
        "levels": len(levels),
        **counts,
        "persons": len(building.persons) if building.persons is not None else 0,
        "area_m2": round(area, 2),
        "per_level": per_level,
    }
