"""Synthetic buildings for benchmarks and tests, and writing a building folder.

``generate_building`` makes a valid building of any size: per level a grid of office
corridors (rows of corridor segments joined end to end, with rungs between neighbouring
rows), elevators joining the levels at the first row, fire doors with codes, offices with a
door and a door sign each, and a persons table in memory (one person per office).
``write_building`` writes ``NAME.sdb`` and ``persons.csv`` into a folder.

Wall helpers (:func:`element`, :func:`plain_wall`, :func:`fill_wall`) are shared with the
shipped buildings' generators. Lengths in these helpers are in centimetres, as in the file.
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path
from typing import Any

from executive.datatypes import Secret
from executive.spatialdb.model import (
    BranchLink,
    Building,
    CodeEntry,
    Corridor,
    Office,
    WallElement,
    WallSide,
)
from executive.spatialdb.persons import Person, PersonsTable
from executive.spatialdb.writer import write_file

LEVEL_HEIGHT_CM = 350
CORRIDOR_WIDTH_CM = 206
CORRIDOR_HEIGHT_CM = 300
_CODE_ALPHABET = "ABCDEFGHJKLMNPQRSTUVWXYZ23456789"


# --------------------------------------------------------------------------- wall helpers


def element(
    type_: int,
    colour: str,
    thickness_cm: float,
    position_cm: float,
    length_cm: float,
    depth_cm: float = 0,
    material: int = 0,
    height_cm: float = 0,
    phone_ref: str = "0",
    local_height_cm: float = 0,
    free: str | int = "0",
) -> WallElement:
    """A wall element from the file's units (cm), converted the way the parser does."""
    return WallElement(
        type_, colour, thickness_cm / 100, position_cm / 100, length_cm / 100, depth_cm / 100,
        material, height_cm / 100, phone_ref, local_height_cm / 100, str(free),
    )


def plain_wall(position_cm: float, length_cm: float) -> WallElement:
    """A plain white wall piece like those of the paper's Fig. 3."""
    return element(1, "ffffff", 20, position_cm, length_cm)


def fill_wall(
    length_cm: float,
    items: Iterable[WallElement],
    openings: Iterable[tuple[float, float]] = (),
) -> WallSide:
    """A wall of ``length_cm`` with ``items`` placed and plain wall filling every gap.

    ``openings`` are ``(start_cm, end_cm)`` spans left open (where a branch leaves).
    Optical lines (46) lie on the floor and are not counted as occupying the wall.
    """
    placed = sorted(items, key=lambda e: e.position_m)
    blocked = sorted(
        [(round(e.position_m * 100, 2), round(e.end_m * 100, 2)) for e in placed
         if e.type != 46]
        + [(float(a), float(b)) for a, b in openings]
    )
    out = list(placed)
    cursor = 0.0
    for start, end in blocked + [(float(length_cm), float(length_cm))]:
        if start > cursor:
            out.append(plain_wall(cursor, round(start - cursor, 2)))
        cursor = max(cursor, end)
    out.sort(key=lambda e: (e.position_m, e.type == 46))
    return WallSide(tuple(out))


def office_front(
    start_cm: float, designator: str, *, door_colour: str = "8b4513"
) -> list[WallElement]:
    """Door sign and office door (type 11) at the start of a room's wall span."""
    return [
        element(36, "00ffff", 1, start_cm + 15, 15, -1, 4, 9, designator, 157),
        element(11, door_colour, 5, start_cm + 30, 100, 10, 3, 210),
    ]


def make_code(rng: random.Random) -> Secret:
    """A random six-character door or elevator code."""
    return Secret("".join(rng.choice(_CODE_ALPHABET) for _ in range(6)))


# --------------------------------------------------------------------------- writing


def write_building(building: Building, folder: str | Path) -> Path:
    """Write ``NAME.sdb`` (canonical form) and its persons CSV into ``folder``.

    The building must have a name; its persons table (if attached) is written as the file
    named by ``persons_ref`` (default ``persons.csv``). Returns the ``.sdb`` path.
    """
    if not building.name:
        raise ValueError("write_building needs a building with a name")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if building.persons is not None and building.persons_ref is None:
        building = replace(building, persons_ref="persons.csv")
    sdb = folder / f"{building.name}.sdb"
    write_file(building, sdb)
    if building.persons is not None and building.persons_ref is not None:
        (folder / building.persons_ref).write_text(
            building.persons.to_csv_text(), encoding="utf-8", newline=""
        )
    return sdb


# --------------------------------------------------------------------------- generator


def generate_building(
    *, corridors: int, wall_elements: int, levels: int = 3, seed: int = 0
) -> Building:
    """A valid synthetic building of ``corridors`` office corridors and about
    ``wall_elements`` wall elements (exact unless too few to close every wall).

    Per level a grid: rows of corridor segments (east-bound, joined end to end) with rungs
    (north-bound) between neighbouring rows; one elevator per 4 segments of the first row
    (at least one) joins all levels. Every fifth corridor has a fire door with a code;
    offices have a door and a door sign; one person per office (in memory).
    """
    if corridors < levels or levels < 1:
        raise ValueError("need at least one level and one corridor per level")
    rng = random.Random(seed)
    per_level = [corridors // levels + (1 if i < corridors % levels else 0)
                 for i in range(levels)]
    cols = max(1, math.ceil(math.sqrt(max(per_level) / 2)))
    # Corridor length from the element budget: an office bay of 300 cm holds 4 elements.
    per_corridor = max(4, wall_elements // max(1, corridors))
    bays = max(1, math.ceil(per_corridor / 8))
    length_cm = 300 * bays + 300
    w = CORRIDOR_WIDTH_CM
    spacing = length_cm + w  # row pitch; segments of a row join end to end

    # Layout: slots (level, kind, row, col) in a fixed order, truncated to the count.
    slots: list[tuple[int, str, int, int]] = []
    for level, count in enumerate(per_level):
        order: list[tuple[int, str, int, int]] = []
        row = 0
        while len(order) < count:
            order.extend((level, "seg", row, c) for c in range(cols))
            order.extend((level, "rung", row, c) for c in range(cols))
            row += 1
        slots.extend(order[:count])
    numbers = {slot: i for i, slot in enumerate(slots)}

    budget = [wall_elements // len(slots) + (1 if i < wall_elements % len(slots) else 0)
              for i in range(len(slots))]
    drafts: dict[int, dict[str, Any]] = {}
    links: dict[tuple[int, int], tuple[int, int]] = {}

    def link(a: tuple[int, int], b: tuple[int, int]) -> None:
        links[a] = b
        links[b] = a

    for slot, number in numbers.items():
        level, kind, row, col = slot
        z = level * LEVEL_HEIGHT_CM
        if kind == "seg":
            origin: tuple[float, float, float] = (col * length_cm, row * spacing, z)
            points = [(0, 0, 0), (length_cm, 0, 0), (length_cm / 2, w / 2, 0),
                      (length_cm / 2, -w / 2, 0)]
            drafts[number] = {"origin": origin, "angle": 0, "points": points, "slot": slot}
            right = numbers.get((level, "seg", row, col + 1))
            if right is not None:
                link((number, 1), (right, 0))
            up = numbers.get((level, "rung", row, col))
            if up is not None:
                link((number, 2), (up, 0))
        else:
            origin = (col * length_cm + length_cm / 2, row * spacing + w / 2, z)
            points = [(0, 0, 0), (spacing - w, 0, 0)]
            drafts[number] = {"origin": origin, "angle": 90, "points": points, "slot": slot}
            top = numbers.get((level, "seg", row + 1, col))
            if top is not None:
                link((number, 1), (top, 3))

    # Elevators at the first row's segments, every 4th column, joining all levels.
    elevator_cols = list(range(0, cols, 4))
    next_number = len(slots)
    elevators: list[tuple[int, int, list[int]]] = []
    for col in elevator_cols:
        stops = [numbers[(lv, "seg", 0, col)] for lv in range(levels)
                 if (lv, "seg", 0, col) in numbers]
        if len(stops) < 2:
            continue
        elevators.append((next_number, col, stops))
        next_number += 1

    door_number = 0
    person_rows: list[Person] = []
    built: list[Corridor] = []
    elevator_at: dict[int, tuple[int, int]] = {}
    for number, _col, stops in elevators:
        for stop, seg in enumerate(stops):
            elevator_at[seg] = (number, stop)
    for number, draft in drafts.items():
        level, kind, row, col = draft["slot"]
        length = length_cm if kind == "seg" else spacing - w
        items: dict[str, list[WallElement]] = {"R": [], "L": []}
        openings: dict[str, list[tuple[float, float]]] = {"R": [], "L": []}
        offices: list[Office] = []
        codes: list[CodeEntry] = []
        if kind == "seg":
            if (number, 2) in links:
                openings["L"].append((length / 2 - w / 2, length / 2 + w / 2))
            if (number, 3) in links:
                openings["R"].append((length / 2 - w / 2, length / 2 + w / 2))
        if number in elevator_at:
            door_number += 1
            items["R"].append(element(14, "c0c0c0", 5, 100, 110, 5, 4, 210, free=door_number))
            codes.append(CodeEntry("door", door_number, make_code(rng)))
        if number % 5 == 0:
            door_number += 1
            items["L"].append(element(13, "ff8000", 8, length - 110, 100, 0, 4, 210,
                                      free=door_number))
            codes.append(CodeEntry("door", door_number, make_code(rng)))
        # Office bays of 300 cm on both sides, wherever the wall is free.
        remaining = budget[number] - 2 * (len(openings["R"]) + len(openings["L"]) + 1)
        for bay in range(bays):
            for side in ("R", "L"):
                start = 300 + bay * 300 if kind == "seg" else 150 + bay * 300
                end = start + 300
                if end > length - 120 or remaining < 4:
                    continue
                if any(a < end and b > start for a, b in openings[side]):
                    continue
                if any(e.position_m * 100 < end and e.end_m * 100 > start
                       for e in items[side]):
                    continue
                designator = f"G{number}-{side}{bay}"
                items[side].extend(office_front(start, designator))
                offices.append(Office(designator, side, start / 100, 300 / 100, 400 / 100,
                                      "office"))
                person_rows.append(Person(
                    f"Person{number}", f"{side}{bay}",
                    f"p{number}.{side.lower()}{bay}@synth.example",
                    f"+49-{number:06d}-{bay}{side}", designator))
                remaining -= 3
        walls = {side: fill_wall(length, items[side], openings[side]) for side in ("R", "L")}
        walls = _spend(walls, budget[number] - len(walls["R"]) - len(walls["L"]))
        branches = tuple(
            BranchLink(b, *links[(number, b)]) for b in range(len(draft["points"]))
            if (number, b) in links
        )
        built.append(Corridor(
            number=number,
            name=f"G{level}-{kind}{row}-{col}",
            type=0,
            width_m=w / 100,
            length_m=length / 100,
            height_m=CORRIDOR_HEIGHT_CM / 100,
            orientation_rad=math.radians(draft["angle"]),
            origin_m=tuple(v / 100 for v in draft["origin"]),  # type: ignore[arg-type]
            branch_points=tuple(tuple(v / 100 for v in p) for p in draft["points"]),  # type: ignore[misc]
            branches=branches,
            right_wall=walls["R"],
            left_wall=walls["L"],
            offices=tuple(offices),
            codes=tuple(codes),
        ))
    for number, col, stops in elevators:
        bottom = drafts[stops[0]]
        x, y, _ = bottom["origin"]
        ex, ey = x + 155, y - w / 2  # the elevator door's centre on the right wall
        built.append(Corridor(
            number=number,
            name=f"Lift-{col}",
            type=2,
            width_m=1.4,
            length_m=1.6,
            height_m=2.3,
            orientation_rad=math.radians(-90),
            origin_m=(ex / 100, ey / 100, 0.0),
            branch_points=tuple(
                (0.0, 0.0, drafts[s]["origin"][2] / 100) for s in stops
            ),
            branches=tuple(BranchLink(i, s, _elevator_branch(drafts[s]))
                           for i, s in enumerate(stops)),
            right_wall=fill_wall(160, [element(1, "c0c0c0", 5, 0, 160, 0, 4)]),
            left_wall=fill_wall(160, [element(1, "c0c0c0", 5, 0, 160, 0, 4)]),
            codes=tuple(
                CodeEntry(kind, i, make_code(rng)) for i in range(len(stops))
                for kind in ("call", "floor")
            ),
        ))
    # Segments hosting an elevator stop get an extra branch point at the elevator door.
    built = _attach_elevators(built, elevators, drafts)
    building = Building(
        name=f"synthetic-{corridors}",
        persons_ref="persons.csv",
        corridors=tuple(built),
    )
    return building.with_persons(PersonsTable.from_persons(person_rows))


def _elevator_branch(draft: dict) -> int:
    return len(draft["points"])


def _attach_elevators(
    built: list[Corridor], elevators: list[tuple[int, int, list[int]]], drafts: dict[int, dict]
) -> list[Corridor]:
    stop_of: dict[int, tuple[int, int]] = {}
    for number, _, stops in elevators:
        for i, s in enumerate(stops):
            stop_of[s] = (number, i)
    out = []
    w = CORRIDOR_WIDTH_CM / 100
    for c in built:
        if c.number in stop_of:
            elevator, stop = stop_of[c.number]
            index = len(c.branch_points)
            c = replace(
                c,
                branch_points=c.branch_points + ((1.55, -w / 2, 0.0),),
                branches=c.branches + (BranchLink(index, elevator, stop),),
            )
        out.append(c)
    return out


def _spend(walls: dict[str, WallSide], extra: int) -> dict[str, WallSide]:
    """Split the longest plain wall pieces until ``extra`` more elements exist."""
    if extra <= 0:
        return walls
    out = {}
    sides = list(walls)
    share = {s: extra // 2 + (1 if i < extra % 2 else 0) for i, s in enumerate(sides)}
    for side in sides:
        elements = list(walls[side].elements)
        for _ in range(share[side]):
            plain = [i for i, e in enumerate(elements) if e.type == 1 and e.length_m >= 0.2]
            if not plain:
                break
            i = max(plain, key=lambda k: elements[k].length_m)
            e = elements[i]
            half = round(e.length_m * 50) / 100  # cm precision, in metres
            first = plain_wall(round(e.position_m * 100, 2), round(half * 100, 2))
            second = plain_wall(round((e.position_m + half) * 100, 2),
                                round((e.length_m - half) * 100, 2))
            elements[i:i + 1] = [first, second]
        out[side] = WallSide(tuple(elements))
    return out
