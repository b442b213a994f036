"""Generate buildings/robobench: the paper's GMD ROBO-BENCH as faithfully as the paper allows.

An H-shaped building on 3 levels (3.5 m apart). Per level five corridors: the west wing
(corridor 10k, the paper's Fig. 3 corridor "T0-Roboter" on level 0: 206 x 2190 x 300 cm,
heading -90 degrees, its right wall starting with Fig. 3's six elements), the crossbar west
(10k+1), the lobby junction (10k+2, type 1), the crossbar east (10k+3) and the east wing
(10k+4). Two elevators (30, 31) stop on every level at the lobby. 84 offices, a post room
and a kitchen (level 0), a meeting room and a storage room on levels 1 and 2; 17 automatic
doors (6 elevator doors, 11 fire doors) with codes; a charging station with an optical line
at the dock (lobby, level 0) and optical lines at every elevator entry. Door sign and door on
every room; fire extinguishers, pillars and niches along the walls.

Deterministic: run ``python buildings/robobench/generate.py`` to rewrite robobench.sdb and
persons.csv beside this file. The committed files are the product; a test checks they match.
All names, codes and persons are fictional.
"""

from __future__ import annotations

import math
import random
import sys
from pathlib import Path

from executive.spatialdb.generate import element, fill_wall, make_code, office_front, write_building
from executive.spatialdb.model import BranchLink, Building, CodeEntry, Corridor, Office, WallElement
from executive.spatialdb.persons import Person, PersonsTable

LEVELS = 3
LEVEL_H = 350
W = 206  # corridor width, cm
H = 300  # corridor height, cm
WING_L = 2190
CROSS_L = 1000
LOBBY_W, LOBBY_L = 400, 600
ROOM_D = 380
JUNCTION = 1095  # along each wing, where the crossbar meets it
LIFT_W, LIFT_L, LIFT_H = 140, 160, 230
LIFT_ALONG = (150, 450)  # lobby positions of elevators A and B (left wall)
LIFTS = (30, 31)

SURNAMES = [
    "Schmidt", "Schneider", "Fischer", "Weber", "Meyer", "Wagner", "Becker", "Schulz",
    "Hoffmann", "Schäfer", "Koch", "Bauer", "Richter", "Klein", "Wolf", "Schröder",
    "Neumann", "Schwarz", "Zimmermann", "Braun", "Krüger", "Hofmann", "Hartmann", "Lange",
    "Schmitt", "Werner", "Schmitz", "Krause", "Meier", "Lehmann", "Schmid", "Schulze",
    "Maier", "Köhler", "Herrmann", "König", "Walter", "Mayer", "Huber", "Kaiser", "Fuchs",
    "Peters", "Lang", "Scholz", "Möller", "Weiß", "Jung", "Hahn", "Schubert", "Vogel",
    "Friedrich", "Keller", "Günther", "Frank", "Berger", "Winkler", "Roth", "Beck",
    "Lorenz", "Baumann", "Franke", "Albrecht", "Schuster", "Simon", "Ludwig", "Böhm",
    "Winter", "Kraus", "Martin", "Schumacher", "Krämer", "Vogt", "Stein", "Jäger", "Otto",
    "Sommer", "Groß", "Seidel", "Heinrich", "Brandt", "Haas", "Schreiber", "Graf",
    "Schulte", "Dietrich", "Ziegler", "Kuhn", "Kühn", "Pohl", "Engel", "Horn", "Busch",
    "Bergmann", "Thomas", "Voigt", "Sauer", "Arnold", "Wolff", "Pfeiffer",
]
FIRST_NAMES = [
    "Lena", "Jonas", "Mia", "Lukas", "Hannah", "Felix", "Sophie", "Paul", "Lea", "Max",
    "Laura", "Tim", "Julia", "Finn", "Sarah", "Leon", "Clara", "Niklas", "Emma", "David",
    "Marie", "Tobias", "Katharina", "Florian", "Johanna", "Moritz", "Lisa", "Simon",
    "Charlotte", "Jan", "Anna", "Erik", "Greta", "Jörg", "Ute", "Jürgen", "Bärbel", "Björn",
]


def _ascii(text: str) -> str:
    table = {"ä": "ae", "ö": "oe", "ü": "ue", "Ä": "Ae", "Ö": "Oe", "Ü": "Ue", "ß": "ss"}
    return "".join(table.get(ch, ch) for ch in text)


class _Plan:
    """Rooms, walls and codes of one corridor while it is being laid out (cm)."""

    def __init__(self, length: int) -> None:
        self.length = length
        self.items: dict[str, list[WallElement]] = {"R": [], "L": []}
        self.openings: dict[str, list[tuple[int, int]]] = {"R": [], "L": []}
        self.offices: list[Office] = []
        self.codes: list[CodeEntry] = []

    def room(self, side: str, start: int, length: int, designator: str, usage: str) -> None:
        # Rooms nobody sits in (kitchen, meeting, storage) get a sign without a reference.
        ref = designator if usage in ("office", "post") else "0"
        self.items[side].extend(office_front(start, ref))
        self.offices.append(Office(designator, side, start / 100, length / 100, ROOM_D / 100,
                                   usage))

    def add(self, side: str, e: WallElement) -> None:
        self.items[side].append(e)

    def walls(self) -> tuple:
        return tuple(fill_wall(self.length, self.items[s], self.openings[s]) for s in "RL")


def _extinguisher(pos: int) -> WallElement:
    return element(31, "ff0000", 16, pos, 53, -16, 3, 120)


def _pillar(pos: int, length: int = 160) -> WallElement:
    return element(16, "ffffff", 25, pos, length, -5, 3, 200)


def _niche(pos: int) -> WallElement:
    return element(21, "ffffff", 20, pos, 80, 30, 2, 220)


def _fire_door(pos: int, number: int) -> WallElement:
    return element(13, "ff8000", 8, pos, 100, 0, 4, 210, free=number)


def build(seed: int = 1999) -> Building:
    """The ROBO-BENCH model (persons attached)."""
    rng = random.Random(seed)
    corridors: list[Corridor] = []
    persons_rooms: list[tuple[str, str]] = []  # (designator, usage)
    door_number = 0

    def next_door() -> int:
        nonlocal door_number
        door_number += 1
        return door_number

    def corridor(number: int, name: str, ctype: int, width: int, length: int, angle: int,
                 origin: tuple[float, float, float], points: list[tuple[float, float, float]],
                 links: list[tuple[int, int, int]], plan: _Plan, height: int = H) -> None:
        right, left = plan.walls()
        corridors.append(Corridor(
            number=number, name=name, type=ctype, width_m=width / 100, length_m=length / 100,
            height_m=height / 100, orientation_rad=math.radians(angle),
            origin_m=tuple(v / 100 for v in origin),  # type: ignore[arg-type]
            branch_points=tuple(tuple(v / 100 for v in p) for p in points),  # type: ignore[misc]
            branches=tuple(BranchLink(*link) for link in links),
            right_wall=right, left_wall=left, offices=tuple(plan.offices),
            codes=tuple(plan.codes),
        ))
        persons_rooms.extend((o.designator, o.usage) for o in plan.offices)

    x_cross_w = W // 2
    x_lobby = x_cross_w + CROSS_L
    x_cross_e = x_lobby + LOBBY_L
    x_east = x_cross_e + CROSS_L + W // 2
    y_bar = -JUNCTION

    for k in range(LEVELS):
        z = k * LEVEL_H
        floor = k + 1
        base = 10 * k
        special = (("post", "kitchen") if k == 0 else ("meeting", "storage"))

        # Wings: heading south; outer wall = west (right) for the west wing, east (left)
        # for the east wing; the crossbar leaves the inner wall at JUNCTION.
        for wing, (block, number, outer, inner, lateral) in enumerate((
            ("C2", base, "R", "L", W // 2),
            ("C3", base + 4, "L", "R", -(W // 2)),
        )):
            plan = _Plan(WING_L)
            # The paper's Fig. 3 prefix: wall, fire extinguisher, wall, protrusion, wall.
            plan.add(outer, _extinguisher(74))
            plan.add(outer, _pillar(244))
            n = 0
            for i in range(5):
                n += 1
                start = 404 + i * 357
                plan.room(outer, start, 357, f"{block}-T{floor}{n}", "office")
                if i == 2:
                    plan.add(outer, _niche(start + 200))
            plan.openings[inner].append((JUNCTION - W // 2, JUNCTION + W // 2))
            for start in (0, 330, 660, 1198, 1528, 1858):
                n += 1
                plan.room(inner, start, 330, f"{block}-T{floor}{n}", "office")
            plan.add(inner, _pillar(1700, 40))
            plan.add(inner, _extinguisher(1400))
            if not (k == 2 and wing == 1):
                number_ = next_door()
                plan.add(inner, _fire_door(850, number_))
                plan.codes.append(CodeEntry("door", number_, make_code(rng)))
            cross = base + 1 if wing == 0 else base + 3
            cross_branch = 0 if wing == 0 else 1
            name = ("T0-Roboter" if k == 0 else f"T{k}-West") if wing == 0 else f"T{k}-Ost"
            x = 0 if wing == 0 else x_east
            corridor(number, name, 0, W, WING_L, -90, (x, 0, z), [(JUNCTION, lateral, 0)],
                     [(0, cross, cross_branch)], plan)

        # Crossbars: heading east; right = south, left = north.
        n = 0
        for bar, (number, x0, starts, fire_at, ext_at) in enumerate((
            (base + 1, x_cross_w, (400, 700), 880, 100),
            (base + 3, x_cross_e, (0, 300), 650, 800),
        )):
            plan = _Plan(CROSS_L)
            for side in ("L", "R"):
                for start in starts:
                    n += 1
                    usage = "office"
                    if n == 1:
                        usage = special[0]
                    elif n == 5:
                        usage = special[1]
                    plan.room(side, start, 300, f"C1-T{floor}{n}", usage)
            number_ = next_door()
            plan.add("L", _fire_door(fire_at, number_))
            plan.codes.append(CodeEntry("door", number_, make_code(rng)))
            plan.add("R", _extinguisher(ext_at))
            if bar == 0:
                links = [(0, base, 0), (1, base + 2, 0)]
            else:
                links = [(0, base + 2, 1), (1, base + 4, 0)]
            corridor(number, f"T{k}-Quer-{'West' if bar == 0 else 'Ost'}", 0, W, CROSS_L, 0,
                     (x0, y_bar, z), [(0, 0, 0), (CROSS_L, 0, 0)], links, plan)

        # The lobby junction with both elevators (left = north wall) and, on level 0, the dock.
        plan = _Plan(LOBBY_L)
        for along in LIFT_ALONG:
            number_ = next_door()
            plan.add("L", element(14, "c0c0c0", 5, along - 55, 110, 5, 4, 210, free=number_))
            plan.add("L", element(46, "000000", 1, along - 5, 10, -150))
            plan.codes.append(CodeEntry("door", number_, make_code(rng)))
        if k == 0:
            plan.add("R", element(41, "00ff00", 30, 250, 100, -30, 4, 60))
            plan.add("R", element(46, "000000", 1, 295, 10, -200))
        else:
            plan.add("R", _extinguisher(250))
        corridor(base + 2, f"T{k}-Foyer", 1, LOBBY_W, LOBBY_L, 0, (x_lobby, y_bar, z),
                 [(0, 0, 0), (LOBBY_L, 0, 0), (LIFT_ALONG[0], LOBBY_W // 2, 0),
                  (LIFT_ALONG[1], LOBBY_W // 2, 0)],
                 [(0, base + 1, 1), (1, base + 3, 0), (2, LIFTS[0], k), (3, LIFTS[1], k)],
                 plan)

    # Elevators: heading north from the lobby's north wall into the cabin; one stop per level.
    for lift, along, label in zip(LIFTS, LIFT_ALONG, "AB", strict=True):
        plan = _Plan(LIFT_L)
        for side in "RL":
            plan.add(side, element(1, "c0c0c0", 5, 0, LIFT_L, 0, 4))
        for stop in range(LEVELS):
            plan.codes.append(CodeEntry("call", stop, make_code(rng)))
            plan.codes.append(CodeEntry("floor", stop, make_code(rng)))
        corridor(lift, f"Aufzug-{label}", 2, LIFT_W, LIFT_L, 90,
                 (x_lobby + along, y_bar + LOBBY_W // 2, 0),
                 [(0, 0, stop * LEVEL_H) for stop in range(LEVELS)],
                 [(stop, 10 * stop + 2, 2 + LIFTS.index(lift)) for stop in range(LEVELS)],
                 plan, height=LIFT_H)

    corridors.sort(key=lambda c: c.number)
    persons = _persons(persons_rooms, rng)
    building = Building(name="robobench", persons_ref="persons.csv", corridors=tuple(corridors))
    return building.with_persons(PersonsTable.from_persons(persons))


def _persons(rooms: list[tuple[str, str]], rng: random.Random) -> list[Person]:
    """One or two fictional persons per office, one in the post room; two Müllers."""
    people: list[Person] = []
    used: set[tuple[str, str]] = {("Müller", "Anna"), ("Müller", "Jan")}
    offices = [d for d, usage in rooms if usage == "office"]
    post = [d for d, usage in rooms if usage == "post"]
    telephones = iter(rng.sample(range(2000, 9999), 400))

    def person(surname: str, first: str, door: str) -> Person:
        local = ".".join(_ascii(part).lower() for part in (first, surname) if part)
        email = f"{local}@robobench.example"
        return Person(surname, first, email, f"+49-2241-14-{next(telephones)}", door)

    for i, door in enumerate(offices):
        count = 2 if i % 4 == 3 else 1
        for _ in range(count):
            if door == "C2-T11" and not any(p.door == door for p in people):
                people.append(person("Müller", "Anna", door))
                continue
            if door == "C3-T25" and not any(p.door == door for p in people):
                people.append(person("Müller", "Jan", door))
                continue
            while True:
                pair = (rng.choice(SURNAMES), rng.choice(FIRST_NAMES))
                if pair not in used:
                    used.add(pair)
                    break
            people.append(person(pair[0], pair[1], door))
    for door in post:
        people.append(person("Poststelle", "", door))
    return people


def main(argv: list[str] | None = None) -> int:
    """Write robobench.sdb and persons.csv beside this script (or into argv[0])."""
    args = sys.argv[1:] if argv is None else argv
    folder = Path(args[0]) if args else Path(__file__).resolve().parent
    path = write_building(build(), folder)
    print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
