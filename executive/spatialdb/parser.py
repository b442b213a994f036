"""Parser of the paper's sectioned spatial-database format (Fig. 3, section 3.2).

``parse_text`` turns the text into a :class:`~executive.spatialdb.model.Building`,
converting centimetres to metres and degrees to radians. Syntax errors raise
:class:`~executive.errors.ConfigError` with the file and line; whatever the input, no other
exception escapes. Semantic checks (links, overlaps, codes, ...) are
:func:`executive.spatialdb.validate.validate_building`'s job. Codes never appear in a
message: values from a ``<Codes>`` line are not echoed.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from types import MappingProxyType
from typing import Any

from executive.datatypes import Secret
from executive.errors import ConfigError
from executive.spatialdb.model import (
    CODE_KINDS,
    USAGES,
    BranchLink,
    Building,
    CodeEntry,
    Corridor,
    Office,
    WallElement,
    WallSide,
)

FILE_SECTIONS = ("Building", "Persons")
CORRIDOR_SECTIONS = ("Corridor", "Branch", "RightWall", "LeftWall", "Office", "Codes")
SECTIONS = FILE_SECTIONS + CORRIDOR_SECTIONS

WALL_FIELDS = (
    "type colour thickness position length depth material height phone_ref local_height free"
)
CORRIDOR_FIELDS = "number name type width length height orientation"
BRANCH_FIELDS = "branch corridor other_branch"
OFFICE_FIELDS = "designator side position length depth usage"
CODE_FIELDS = "kind number code"

#: Integer fields hold at most this many digits (any plausible value has far fewer; the
#: ranges are validation's job). Longer ones would not fit numpy's int64, and past 4,300
#: digits Python refuses to convert them at all.
MAX_INT_DIGITS = 18
#: Tokens echoed in a message are cut to this many characters.
MAX_SHOWN = 40

_INT = re.compile(r"[+-]?[0-9]+\Z")
_NUM = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\Z")
_HEX = frozenset("0123456789abcdefABCDEF")
_ELISION = ("..", "...")
_INF = math.inf


def parse_file(path: str | Path) -> Building:
    """Parse the ``.sdb`` file at ``path`` (UTF-8); unreadable files raise ConfigError."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read building: {exc.strerror or exc}", path=path) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise ConfigError("file is not valid UTF-8", path=path, line=line) from None
    return parse_text(text, str(path))


def parse_text(text: str, path: str = "<input>") -> Building:
    """Parse spatial-database text; ``path`` names the source in error messages."""
    return _Parser(text, str(path)).run()


# --------------------------------------------------------------------------- field helpers


def _err(message: str, path: str, line: int) -> ConfigError:
    return ConfigError(message, path=path, line=line)


def shown_token(token: str) -> str:
    """``token`` quoted for a message, cut to :data:`MAX_SHOWN` characters."""
    if len(token) > MAX_SHOWN:
        return repr(token[:MAX_SHOWN]) + f"... ({len(token)} characters)"
    return repr(token)


def _int(token: str, name: str, path: str, line: int, *, secret: bool = False) -> int:
    if not _INT.match(token):
        shown = "" if secret else f", got {shown_token(token)}"
        raise _err(f"field '{name}' must be an integer{shown}", path, line)
    digits = len(token.lstrip("+-"))
    if digits > MAX_INT_DIGITS:
        raise _err(f"field '{name}' is out of range: an integer of {digits} digits"
                   f" (at most {MAX_INT_DIGITS})", path, line)
    return int(token)


def _num(token: str, name: str, path: str, line: int) -> float:
    if not _NUM.match(token):
        raise _err(f"field '{name}' must be a number, got {shown_token(token)}", path, line)
    value = float(token)
    if not math.isfinite(value):
        raise _err(f"field '{name}' is out of range, got {shown_token(token)}", path, line)
    return value


def _count(
    tokens: list[str], expected: int, section: str, fields: str, path: str, line: int
) -> None:
    if len(tokens) != expected:
        raise _err(
            f"<{section}> line needs {expected} fields ({fields}), got {len(tokens)}", path, line
        )


def _colour(token: str, path: str, line: int) -> str:
    if len(token) != 6 or not _HEX.issuperset(token):
        raise _err(f"field 'colour' must be 6 hex digits (rrggbb), got {shown_token(token)}",
                   path, line)
    return token


def _wall_element(
    tokens: list[str], raw: str, path: str, line: int, section: str
) -> WallElement:
    """Parse one wall line; the fast path converts directly, the slow one names the field."""
    if len(tokens) != 11:
        _count(tokens, 11, section, WALL_FIELDS, path, line)
    t0, colour, t2, t3, t4, t5, t6, t7, phone, t9, free = tokens
    if len(t0) > MAX_INT_DIGITS or len(t6) > MAX_INT_DIGITS:
        return _wall_element_strict(tokens, path, line)
    try:
        etype = int(t0)
        material = int(t6)
        thickness = float(t2)
        position = float(t3)
        length = float(t4)
        depth = float(t5)
        height = float(t7)
        local = float(t9)
    except ValueError:
        return _wall_element_strict(tokens, path, line)
    total = thickness + position + length + depth + height + local
    if (
        total != total
        or total == _INF
        or total == -_INF
        or "_" in raw
        or not raw.isascii()
        or len(colour) != 6
        or not _HEX.issuperset(colour)
    ):
        return _wall_element_strict(tokens, path, line)
    return WallElement(
        etype,
        colour,
        thickness / 100,
        position / 100,
        length / 100,
        depth / 100,
        material,
        height / 100,
        phone,
        local / 100,
        free,
        line,
    )


def _wall_element_strict(tokens: list[str], path: str, line: int) -> WallElement:
    t0, colour, t2, t3, t4, t5, t6, t7, phone, t9, free = tokens
    return WallElement(
        _int(t0, "type", path, line),
        _colour(colour, path, line),
        _num(t2, "thickness", path, line) / 100,
        _num(t3, "position", path, line) / 100,
        _num(t4, "length", path, line) / 100,
        _num(t5, "depth", path, line) / 100,
        _int(t6, "material", path, line),
        _num(t7, "height", path, line) / 100,
        phone,
        _num(t9, "local_height", path, line) / 100,
        free,
        line,
    )


# --------------------------------------------------------------------------- the parser


class _CorridorDraft:
    """The sections of one corridor collected so far."""

    __slots__ = ("fields", "sections", "elided", "elided_lines")

    def __init__(self, fields: dict[str, Any], line: int) -> None:
        self.fields = fields
        self.sections: dict[str, int] = {"Corridor": line}
        self.elided: set[str] = set()
        self.elided_lines: dict[str, int] = {}

    def build(self) -> Corridor:
        f = self.fields
        plain = {k for k in self.elided if k not in ("RightWall", "LeftWall")}
        return Corridor(
            number=f["number"],
            name=f["name"],
            type=f["type"],
            width_m=f["width_m"],
            length_m=f["length_m"],
            height_m=f["height_m"],
            orientation_rad=f["orientation_rad"],
            origin_m=f["origin_m"],
            branch_points=f["branch_points"],
            branches=tuple(f.get("branches", ())),
            right_wall=WallSide(
                tuple(f.get("right", ())),
                "RightWall" in self.elided,
                self.elided_lines.get("RightWall", 0),
            ),
            left_wall=WallSide(
                tuple(f.get("left", ())),
                "LeftWall" in self.elided,
                self.elided_lines.get("LeftWall", 0),
            ),
            offices=tuple(f.get("offices", ())),
            codes=tuple(f.get("codes", ())),
            elided=frozenset(plain),
            line=f["line"],
            points_line=f["points_line"],
            elided_lines=MappingProxyType(
                {k: v for k, v in self.elided_lines.items() if k in plain}
            ),
        )


class _Parser:
    def __init__(self, text: str, path: str) -> None:
        self.text = text
        self.path = path
        self.corridors: list[Corridor] = []
        self.draft: _CorridorDraft | None = None
        self.file_sections: dict[str, int] = {}
        self.building_name: str | None = None
        self.persons_ref: str | None = None
        self.file_elided: dict[str, int] = {}
        self.data_lines: dict[str, int] = {}

    def error(self, message: str, line: int) -> ConfigError:
        # a message quotes the file's text: a tab in it is shown as \x09 like any other
        # control character, so each message stays one plain line
        return ConfigError(message.replace("\t", "\\x09"), path=self.path, line=line)

    def run(self) -> Building:
        path = self.path
        section: str | None = None
        opened = 0
        body: list[tuple[int, str, list[str]]] = []
        elided = 0
        for lineno, raw in enumerate(self.text.split("\n"), 1):
            s = raw.strip()
            if not s or s[0] == "#":
                continue
            if s[0] == "<" and s[-1] == ">" and len(s) > 2:
                closing = s[1] == "/"
                name = s[2:-1] if closing else s[1:-1]
                if name not in SECTIONS:
                    shown = name if len(name) <= 40 else name[:40] + "..."
                    raise self.error(
                        f"unknown section <{shown}> (known: {', '.join(SECTIONS)})", lineno
                    )
                if closing:
                    if section is None:
                        raise self.error(f"</{name}> without an open <{name}>", lineno)
                    if name != section:
                        raise self.error(
                            f"</{name}> closes <{section}> opened at line {opened}", lineno
                        )
                    self.section(section, opened, body, elided, lineno)
                    section, body, elided = None, [], 0
                else:
                    if section is not None:
                        raise self.error(
                            f"<{name}> inside <{section}> (opened at line {opened});"
                            f" close it with </{section}> first",
                            lineno,
                        )
                    section, opened = name, lineno
                continue
            if section is None:
                raise self.error("text outside a section", lineno)
            if s in _ELISION:
                elided = lineno
                continue
            body.append((lineno, raw, s.split()))
        if section is not None:
            raise ConfigError(
                f"<{section}> is never closed (expected </{section}>)", path=path, line=opened
            )
        self.finish_corridor()
        return Building(
            name=self.building_name,
            persons_ref=self.persons_ref,
            corridors=tuple(self.corridors),
            elided=frozenset(self.file_elided),
            source=path,
            name_line=self.data_lines.get("Building", 0),
            persons_line=self.data_lines.get("Persons", 0),
            elided_lines=MappingProxyType(dict(self.file_elided)),
        )

    def finish_corridor(self) -> None:
        if self.draft is not None:
            self.corridors.append(self.draft.build())
            self.draft = None

    # ------------------------------------------------------------------ sections

    def section(
        self, name: str, opened: int, body: list[tuple[int, str, list[str]]], elided: int,
        closed: int,
    ) -> None:
        if name in FILE_SECTIONS:
            self.file_section(name, opened, body, elided)
            return
        if name == "Corridor":
            self.finish_corridor()
            self.draft = _CorridorDraft(self.corridor(opened, body, closed), opened)
        else:
            draft = self.draft
            if draft is None:
                raise self.error(
                    f"<{name}> before the first <Corridor>; it must follow the corridor it"
                    " belongs to",
                    opened,
                )
            if name in draft.sections:
                raise self.error(
                    f"second <{name}> section for corridor {draft.fields['number']}"
                    f" (first at line {draft.sections[name]})",
                    opened,
                )
            draft.sections[name] = opened
            self.corridor_part(name, body, draft)
        if elided and self.draft is not None:
            self.draft.elided.add(name)
            self.draft.elided_lines[name] = elided

    def file_section(
        self, name: str, opened: int, body: list[tuple[int, str, list[str]]], elided: int
    ) -> None:
        if name in self.file_sections:
            raise self.error(
                f"duplicate <{name}> section (first at line {self.file_sections[name]})", opened
            )
        if self.draft is not None or self.corridors:
            raise self.error(f"<{name}> must come before the first <Corridor>", opened)
        self.file_sections[name] = opened
        if elided:
            self.file_elided[name] = elided
        if len(body) != 1:
            what = "NAME" if name == "Building" else "csv FILENAME"
            raise self.error(f"<{name}> needs exactly one line ({what}), got {len(body)}", opened)
        lineno, _, tokens = body[0]
        self.data_lines[name] = lineno
        if name == "Building":
            if len(tokens) != 1:
                raise self.error(
                    f"<Building> line needs 1 field (name, a single token), got {len(tokens)}",
                    lineno,
                )
            self.building_name = tokens[0]
        else:
            if len(tokens) != 2:
                raise self.error(
                    f"<Persons> line needs 2 fields (csv FILENAME), got {len(tokens)}", lineno
                )
            if tokens[0] != "csv":
                raise self.error(
                    f"<Persons> table kind must be 'csv', got {shown_token(tokens[0])}", lineno
                )
            self.persons_ref = tokens[1]

    def corridor(
        self, opened: int, body: list[tuple[int, str, list[str]]], closed: int
    ) -> dict[str, Any]:
        path = self.path
        if len(body) != 2:
            raise self.error(
                "<Corridor> needs 2 lines (number name type width length height orientation;"
                f" then x y z and one x y z per branch point), got {len(body)}",
                opened,
            )
        (l1, _, t1), (l2, _, t2) = body
        _count(t1, 7, "Corridor", CORRIDOR_FIELDS, path, l1)
        fields: dict[str, Any] = {
            "line": l1,
            "points_line": l2,
            "number": _int(t1[0], "number", path, l1),
            "name": t1[1],
            "type": _int(t1[2], "type", path, l1),
            "width_m": _num(t1[3], "width", path, l1) / 100,
            "length_m": _num(t1[4], "length", path, l1) / 100,
            "height_m": _num(t1[5], "height", path, l1) / 100,
            "orientation_rad": math.radians(_num(t1[6], "orientation", path, l1)),
        }
        if len(t2) < 3 or len(t2) % 3:
            raise self.error(
                "corridor position line needs x y z and then x y z per branch point"
                f" (a multiple of 3 numbers), got {len(t2)}",
                l2,
            )
        names = ("x", "y", "z")
        values = [_num(tok, names[i % 3], path, l2) / 100 for i, tok in enumerate(t2)]
        fields["origin_m"] = (values[0], values[1], values[2])
        fields["branch_points"] = tuple(
            (values[i], values[i + 1], values[i + 2]) for i in range(3, len(values), 3)
        )
        return fields

    def corridor_part(
        self, name: str, body: list[tuple[int, str, list[str]]], draft: _CorridorDraft
    ) -> None:
        path = self.path
        fields = draft.fields
        if name == "Branch":
            links = []
            for lineno, _, t in body:
                _count(t, 3, name, BRANCH_FIELDS, path, lineno)
                links.append(
                    BranchLink(
                        _int(t[0], "branch", path, lineno),
                        _int(t[1], "corridor", path, lineno),
                        _int(t[2], "other_branch", path, lineno),
                        lineno,
                    )
                )
            fields["branches"] = links
        elif name in ("RightWall", "LeftWall"):
            key = "right" if name == "RightWall" else "left"
            fields[key] = [_wall_element(t, raw, path, ln, name) for ln, raw, t in body]
        elif name == "Office":
            offices = []
            for lineno, _, t in body:
                _count(t, 6, name, OFFICE_FIELDS, path, lineno)
                side = t[1]
                if side not in ("R", "L"):
                    raise self.error(
                        f"field 'side' must be R or L, got {shown_token(side)}", lineno
                    )
                usage = t[5]
                if usage not in USAGES:
                    raise self.error(
                        f"field 'usage' must be one of {'|'.join(USAGES)},"
                        f" got {shown_token(usage)}",
                        lineno,
                    )
                offices.append(
                    Office(
                        t[0],
                        side,
                        _num(t[2], "position", path, lineno) / 100,
                        _num(t[3], "length", path, lineno) / 100,
                        _num(t[4], "depth", path, lineno) / 100,
                        usage,
                        lineno,
                    )
                )
            fields["offices"] = offices
        elif name == "Codes":
            codes = []
            for lineno, _, t in body:
                # Never echo a token of a code line: it may be the code itself.
                if len(t) != 3:
                    raise self.error(
                        f"<Codes> line needs 3 fields ({CODE_FIELDS}), got {len(t)}", lineno
                    )
                if t[0] not in CODE_KINDS:
                    raise self.error(
                        f"field 'kind' of a code must be one of {'|'.join(CODE_KINDS)}", lineno
                    )
                codes.append(
                    CodeEntry(t[0], _int(t[1], "number", path, lineno, secret=True),
                              Secret(t[2]), lineno)
                )
            fields["codes"] = codes
