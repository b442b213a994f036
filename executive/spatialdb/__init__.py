"""The spatial database of the paper (section 3.2, Fig. 3): model, parser, writer, checks.

Public API (keep stable; planners, exporters, the simulator and the CLI build on it)::

    parse_text, parse_file, write_text, write_file      # the format, lossless
    load_building, validate_building                    # a building folder, all problems
    Building, Corridor, BranchLink, WallSide, WallElement, Office, CodeEntry, Place
    PersonsTable, Person                                # persons in SQLite
    Topology                                            # the corridor graph
    floor_geometry, FloorGeometry, SegmentKind          # 2D geometry per level
    building_summary                                    # counts and area
    generate_building, write_building                   # synthetic buildings

Units are SI inside (metres, radians); the file keeps the paper's centimetres and degrees.
"""

from __future__ import annotations

from executive.spatialdb.generate import generate_building, write_building
from executive.spatialdb.geometry import FloorGeometry, SegmentKind, floor_geometry
from executive.spatialdb.model import (
    BranchLink,
    Building,
    CodeEntry,
    Corridor,
    CorridorType,
    ElementKind,
    Office,
    Place,
    PlaceError,
    WallElement,
    WallSide,
    element_kind,
)
from executive.spatialdb.parser import parse_file, parse_text
from executive.spatialdb.persons import Person, PersonsTable
from executive.spatialdb.summary import building_summary
from executive.spatialdb.topology import Edge, Topology
from executive.spatialdb.validate import load_building, validate_building
from executive.spatialdb.writer import write_file, write_text

__all__ = [
    "BranchLink",
    "Building",
    "CodeEntry",
    "Corridor",
    "CorridorType",
    "Edge",
    "ElementKind",
    "FloorGeometry",
    "Office",
    "Person",
    "PersonsTable",
    "Place",
    "PlaceError",
    "SegmentKind",
    "Topology",
    "WallElement",
    "WallSide",
    "building_summary",
    "element_kind",
    "floor_geometry",
    "generate_building",
    "load_building",
    "parse_file",
    "parse_text",
    "validate_building",
    "write_building",
    "write_file",
    "write_text",
]
