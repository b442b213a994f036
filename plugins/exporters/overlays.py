"""Overlay data the exporters draw on top of a building (robot paths, event markers).

``overlays`` passed to an exporter may hold:

* ``"paths"``: ``{label: [(level, x_m, y_m), ...]}`` — e.g. each robot's trajectory;
* ``"markers"``: ``[{"level": int, "x_m": float, "y_m": float, "label": str,
  "kind": str}, ...]`` — deliveries, incidents, faults.

Both are optional; a missing key draws nothing.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np


def paths_on_level(overlays: Mapping[str, Any] | None, level: int) -> dict[str, np.ndarray]:
    """The overlay paths on ``level`` as ``{label: (K, 2) array}`` (empty ones dropped).

    A path that leaves the level and comes back is kept as one array with a NaN row at
    each break, so a plot does not join the two visits.
    """
    out: dict[str, np.ndarray] = {}
    for label, points in (overlays or {}).get("paths", {}).items():
        rows: list[tuple[float, float]] = []
        previous_on = False
        for lvl, x, y in points:
            if lvl == level:
                rows.append((float(x), float(y)))
                previous_on = True
            elif previous_on:
                rows.append((np.nan, np.nan))
                previous_on = False
        if any(not np.isnan(r[0]) for r in rows):
            out[str(label)] = np.array(rows, dtype=np.float64)
    return out


def markers_on_level(overlays: Mapping[str, Any] | None, level: int) -> list[dict[str, Any]]:
    """The overlay markers on ``level``."""
    return [m for m in (overlays or {}).get("markers", []) if int(m.get("level", 0)) == level]
