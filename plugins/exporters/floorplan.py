"""Layer V: SVG and PNG floor plans per level, drawn with matplotlib.

Corridors are shaded with their numbers, rooms outlined with their designators, walls,
doors (automatic doors in red with their number, elevator doors in purple), fixtures,
elevator cabins and chargers drawn by kind; overlay paths and markers (robot trajectories,
deliveries, incidents) on top. Codes never appear.

Names come from the building file and overlays and may be hostile: each is drawn as plain
text (no mathtext, so ``$...$`` is not parsed), with control characters shown as ``\\xNN``
(XML does not allow them, even escaped); matplotlib's SVG writer escapes ``<``, ``&`` and
quotes.

The plan's limits hold every segment, corridor, room and cabin, and every text is clipped to
the axes: the saved picture (``bbox_inches="tight"``) keeps the figure's size whatever lies
where, where a label far off the plan once grew it past what the PNG writer can allocate.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from executive.hookspecs import hookimpl
from executive.interfaces import Exporter
from executive.spatialdb import Building, floor_geometry


class _FloorPlanExporter(Exporter):
    """Shared drawing of the SVG and PNG exporters (not registered itself)."""

    #: The matplotlib backend module that writes the file.
    backend = "matplotlib.backends.backend_agg"

    def export(
        self, building: Building, out_dir: Path, *, overlays: Mapping[str, Any] | None = None
    ) -> list[Path]:
        """Write one floor plan per level; return the paths."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        stem = building.file_stem
        written = []
        import matplotlib  # here, not at the top: see plugins.exporters.floorplan_draw
        from matplotlib.figure import Figure

        from plugins.exporters.floorplan_draw import draw_floor

        canvas = importlib.import_module(self.backend).FigureCanvas
        with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": "ariadne"}):
            for level in range(len(building.levels)):
                geometry = floor_geometry(building, level)
                figure = Figure(figsize=(14, 10), dpi=150)
                canvas(figure)
                draw_floor(figure, building, geometry, overlays)
                target = out_dir / f"{stem}-level{level}{self.suffix}"
                figure.savefig(target, bbox_inches="tight", metadata=self._metadata())
                written.append(target)
        return written

    def _metadata(self) -> dict[str, Any]:
        return {}


class SvgFloorPlanExporter(_FloorPlanExporter):
    """SVG floor plans per level (matplotlib), text kept as text."""

    name = "svg"
    suffix = ".svg"
    backend = "matplotlib.backends.backend_svg"

    def _metadata(self) -> dict[str, Any]:
        return {"Date": None}  # reproducible files


class PngFloorPlanExporter(_FloorPlanExporter):
    """PNG floor plans per level (matplotlib, 150 dpi)."""

    name = "png"
    suffix = ".png"


@hookimpl
def register_exporters() -> list[type[Exporter]]:
    """The SVG and PNG floor-plan exporters."""
    return [SvgFloorPlanExporter, PngFloorPlanExporter]
