"""Writer of the spatial-database format in canonical form.

Canonical form: optional ``<Building>`` then ``<Persons>``, then per corridor in order
``<Corridor>``, ``<Branch>``, ``<RightWall>``, ``<LeftWall>``, ``<Office>``, ``<Codes>`` — a
section only when it has lines or is elided (``..`` as its last line); exactly one blank line
between sections; single spaces between fields; numbers as integers when integral, else the
shortest decimal (``20.5``); the text ends with ``\\n``. Lengths are quantised to 0.1 mm
(0.01 cm) and angles to 1e-6 degree, which is what makes ``parse(write(b)) == b`` exact for
values the parser produces.

Codes are written here and nowhere else: this is the file they live in.
"""

from __future__ import annotations

import math
from pathlib import Path

from executive.spatialdb.model import Building, Corridor, WallElement


def format_number(value: float, decimals: int) -> str:
    """``value`` rounded to ``decimals`` places, as an integer when integral."""
    rounded = round(value, decimals)
    if rounded == 0:
        return "0"
    if rounded.is_integer():
        return str(int(rounded))
    return f"{rounded:.{decimals}f}".rstrip("0").rstrip(".")


def cm(value_m: float) -> str:
    """A length in metres as the file's centimetres (0.01 cm resolution)."""
    return format_number(value_m * 100, 2)


def deg(value_rad: float) -> str:
    """An angle in radians as the file's degrees (1e-6 degree resolution)."""
    return format_number(math.degrees(value_rad), 6)


def _token(value: str, what: str) -> str:
    if not value or len(value.split()) != 1 or value.split()[0] != value:
        raise ValueError(f"{what} must be a single non-empty token, got {value!r}")
    return value


def wall_line(e: WallElement) -> str:
    """One wall element as its 11-field line."""
    return (
        f"{e.type} {e.colour} {cm(e.thickness_m)} {cm(e.position_m)} {cm(e.length_m)} "
        f"{cm(e.depth_m)} {e.material} {cm(e.height_m)} {_token(e.phone_ref, 'phone_ref')} "
        f"{cm(e.local_height_m)} {_token(e.free, 'free entry')}"
    )


def _section(out: list[str], name: str, lines: list[str], elided: bool) -> None:
    if not lines and not elided:
        return
    if out:
        out.append("")
    out.append(f"<{name}>")
    out.extend(lines)
    if elided:
        out.append("..")
    out.append(f"</{name}>")


def _corridor(out: list[str], c: Corridor) -> None:
    points = [cm(v) for v in c.origin_m]
    for point in c.branch_points:
        points.extend(cm(v) for v in point)
    _section(
        out,
        "Corridor",
        [
            f"{c.number} {_token(c.name, 'corridor name')} {c.type} {cm(c.width_m)} "
            f"{cm(c.length_m)} {cm(c.height_m)} {deg(c.orientation_rad)}",
            " ".join(points),
        ],
        "Corridor" in c.elided,
    )
    _section(
        out,
        "Branch",
        [f"{b.branch} {b.corridor} {b.other_branch}" for b in c.branches],
        "Branch" in c.elided,
    )
    _section(out, "RightWall", [wall_line(e) for e in c.right_wall.elements], c.right_wall.elided)
    _section(out, "LeftWall", [wall_line(e) for e in c.left_wall.elements], c.left_wall.elided)
    _section(
        out,
        "Office",
        [
            f"{_token(o.designator, 'designator')} {o.side} {cm(o.position_m)} "
            f"{cm(o.length_m)} {cm(o.depth_m)} {o.usage}"
            for o in c.offices
        ],
        "Office" in c.elided,
    )
    _section(
        out,
        "Codes",
        [f"{k.kind} {k.number} {_token(k.code.reveal(), 'code')}" for k in c.codes],
        "Codes" in c.elided,
    )


def write_text(building: Building) -> str:
    """The building in canonical text form (see the module docstring)."""
    out: list[str] = []
    if building.name is not None or "Building" in building.elided:
        _section(out, "Building", [_token(building.name or "", "building name")],
                 "Building" in building.elided)
    if building.persons_ref is not None or "Persons" in building.elided:
        _section(out, "Persons", [f"csv {_token(building.persons_ref or '', 'persons file')}"],
                 "Persons" in building.elided)
    for corridor in building.corridors:
        _corridor(out, corridor)
    return "\n".join(out) + "\n" if out else ""


def write_file(building: Building, path: str | Path) -> None:
    """Write the building's canonical text to ``path`` (UTF-8, ``\\n`` line ends)."""
    Path(path).write_text(write_text(building), encoding="utf-8", newline="\n")
