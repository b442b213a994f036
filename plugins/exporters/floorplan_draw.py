"""The drawing of the floor-plan exporters (matplotlib), imported only when one exports.

Kept apart from :mod:`plugins.exporters.floorplan` so that listing the plugins, which imports
every plugin module, does not import matplotlib (about a second of every command's
start-up).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure

from executive.errors import escape_controls
from executive.spatialdb import Building, FloorGeometry, SegmentKind
from plugins.exporters.overlays import markers_on_level, paths_on_level

#: How each segment kind is drawn: (colour, line width).
STYLE: dict[SegmentKind, tuple[str, float]] = {
    SegmentKind.WALL: ("#202020", 1.6),
    SegmentKind.END_WALL: ("#202020", 1.6),
    SegmentKind.NICHE: ("#202020", 1.2),
    SegmentKind.GLASS: ("#4fa3d9", 1.6),
    SegmentKind.DOOR: ("#a0522d", 2.2),
    SegmentKind.AUTOMATIC_DOOR: ("#d62728", 3.0),
    SegmentKind.ELEVATOR_DOOR: ("#9467bd", 3.0),
    SegmentKind.PROTRUSION: ("#ff7f0e", 1.6),
    SegmentKind.FIRE_EXTINGUISHER: ("#e31a1c", 2.4),
    SegmentKind.DOOR_SIGN: ("#17becf", 2.4),
    SegmentKind.CHARGER: ("#2ca02c", 3.0),
    SegmentKind.LINE: ("#2ca02c", 0.8),
    SegmentKind.ELEVATOR_CABIN: ("#9467bd", 1.2),
}

ROOM_COLOURS = {
    "office": "#f3efe0",
    "post": "#d9ead3",
    "kitchen": "#fce5cd",
    "meeting": "#d9d2e9",
    "storage": "#eeeeee",
    "other": "#eeeeee",
}

MARKER_STYLE = {
    "delivery": ("#2ca02c", "v"),
    "pickup": ("#1f77b4", "^"),
    "incident": ("#d62728", "X"),
}


def _plain(text: object) -> str:
    """A name as one line of drawable text (control characters escaped)."""
    return escape_controls(str(text), one_line=True)


def draw_floor(
    figure: Figure, building: Building, geometry: FloorGeometry, overlays: Mapping[str, Any] | None
) -> None:
    """Draw one level's floor plan (and overlays) onto ``figure``."""
    ax = figure.add_subplot(1, 1, 1)
    name = _plain(building.name or Path(building.source).stem)
    ax.set_title(f"{name} — level {geometry.level} (z = {geometry.z_m:.1f} m)", parse_math=False)
    if geometry.corridor_outlines:
        ax.add_collection(
            PolyCollection(geometry.corridor_outlines, facecolors="#e8eef7", edgecolors="none")
        )
    if geometry.office_polygons:
        colours = [ROOM_COLOURS.get(u, "#eeeeee") for u in geometry.office_usages]
        ax.add_collection(
            PolyCollection(
                geometry.office_polygons, facecolors=colours, edgecolors="#9a9a9a", linewidths=0.4
            )
        )
        for designator, usage, polygon in zip(
            geometry.office_designators,
            geometry.office_usages,
            geometry.office_polygons,
            strict=True,
        ):
            cx, cy = polygon.mean(axis=0)
            shown = _plain(designator)
            text = shown if usage == "office" else f"{shown}\n({_plain(usage)})"
            ax.text(cx, cy, text, ha="center", va="center", fontsize=4.5, color="#555555",
                    parse_math=False, clip_on=True)
    if geometry.elevator_cabins:
        ax.add_collection(
            PolyCollection(geometry.elevator_cabins, facecolors="#e4dcf2", edgecolors="#9467bd")
        )
        for number, cabin in zip(geometry.elevator_numbers, geometry.elevator_cabins, strict=True):
            cx, cy = cabin.mean(axis=0)
            ax.text(cx, cy, f"E{number}", ha="center", va="center", fontsize=6, color="#5b3f8c",
                    clip_on=True)
    for kind, (colour, width) in STYLE.items():
        mask = geometry.kinds == kind
        if mask.any():
            lines = geometry.segments[mask].reshape(-1, 2, 2)
            style = "dashed" if kind == SegmentKind.LINE else "solid"
            ax.add_collection(
                LineCollection(lines, colors=colour, linewidths=width, linestyles=style)
            )
    automatic = np.isin(geometry.kinds, [SegmentKind.AUTOMATIC_DOOR, SegmentKind.ELEVATOR_DOOR])
    for (x0, y0, x1, y1), number in zip(
        geometry.segments[automatic], geometry.door_numbers[automatic], strict=True
    ):
        if number >= 0:
            ax.text(
                (x0 + x1) / 2,
                (y0 + y1) / 2,
                f"D{number}",
                fontsize=5,
                color="#b00000",
                ha="center",
                va="bottom",
                clip_on=True,
            )
    for number, (x, y) in zip(geometry.corridor_numbers, geometry.label_points, strict=True):
        ax.text(
            x,
            y,
            str(number),
            ha="center",
            va="center",
            fontsize=8,
            color="#1f4e9c",
            fontweight="bold",
            clip_on=True,
        )
    if len(geometry.chargers):
        ax.plot(
            geometry.chargers[:, 0],
            geometry.chargers[:, 1],
            "s",
            color="#2ca02c",
            markersize=5,
            label="charger",
        )
    for label, path in paths_on_level(overlays, geometry.level).items():
        # an estimated path (layer III's belief) is drawn dashed over the true one
        estimated = label.endswith("(estimated)")
        ax.plot(path[:, 0], path[:, 1], linewidth=0.8 if estimated else 1.2,
                linestyle="--" if estimated else "-", label=_plain(label))
    for marker in markers_on_level(overlays, geometry.level):
        colour, symbol = MARKER_STYLE.get(str(marker.get("kind")), ("#000000", "o"))
        ax.plot(marker["x_m"], marker["y_m"], symbol, color=colour, markersize=5)
        ax.annotate(
            _plain(marker.get("label", "")),
            (marker["x_m"], marker["y_m"]),
            fontsize=4.5,
            xytext=(3, 3),
            textcoords="offset points",
            parse_math=False,
            annotation_clip=True,
            clip_on=True,
        )
    xmin, ymin, xmax, ymax = geometry.bounds
    margin = 2.0
    ax.set_xlim(xmin - margin, xmax + margin)
    ax.set_ylim(ymin - margin, ymax + margin)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if ax.get_legend_handles_labels()[0]:
        for entry in ax.legend(loc="upper right", fontsize=6).get_texts():
            entry.set_parse_math(False)
