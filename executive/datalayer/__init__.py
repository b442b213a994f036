"""Layer I, the data layer: scan geometry, zones and the per-robot processing loop.

- :mod:`executive.datalayer.points`: polar to robot-frame x/y, merging front and rear
  scanners, downsampling (closest return per sector);
- :mod:`executive.datalayer.zones`: warning and protection zones, the zones file and the
  O(n) checks;
- :mod:`executive.datalayer.layer`: :class:`DataLayer`, which ties them together with the
  fail-safe watchdog.
"""

from __future__ import annotations

from executive.datalayer.layer import DEFAULT_CYCLE_S, WATCHDOG_ZONE, DataLayer
from executive.datalayer.points import (
    BeamGeometry,
    Downsampler,
    downsample,
    downsample_scan,
    merge_scans,
    polar_to_xy,
    polar_to_xy_batch,
)
from executive.datalayer.zones import (
    STATE_CODES,
    CompiledZones,
    Zone,
    ZoneBatch,
    ZoneSet,
    ZoneShape,
    default_zones,
    load_zones,
    parse_zones,
)

__all__ = [
    "DEFAULT_CYCLE_S",
    "STATE_CODES",
    "WATCHDOG_ZONE",
    "BeamGeometry",
    "CompiledZones",
    "DataLayer",
    "Downsampler",
    "Zone",
    "ZoneBatch",
    "ZoneSet",
    "ZoneShape",
    "default_zones",
    "downsample",
    "downsample_scan",
    "load_zones",
    "merge_scans",
    "parse_zones",
    "polar_to_xy",
    "polar_to_xy_batch",
]
