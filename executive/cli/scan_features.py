"""``ariadne scans features LOG``: run a layer II feature extractor over a laser log.

Adds the ``features`` command to the ``scans`` typer app (:func:`register`; the lead wires
it). Each scan goes through the data layer (:class:`executive.datalayer.DataLayer`) and the
chosen extractor (``--extractor roco|split-merge``, any registered ``feature_extractor``
name; ``-`` and ``_`` are the same), with the previous result handed on as the stream's
previous orientation. ``--json`` prints one object per scan with the keys ``stamp``,
``corridor``, ``reason`` (when no corridor), ``width_m``, ``wall_orientation_deg``,
``robot_orientation_deg``, ``navigation_orientation_deg``, ``quality_m``, ``landmarks``
(``type``, ``x_m``, ``y_m``, ``extent_m``) and ``obstacles`` (``x_m``, ``y_m``,
``extent_m``, ``class``, ``right_gap_m``, ``left_gap_m``: the free widths beside it to the
walls), ``null`` for nan. Without ``--json`` one readable line per scan.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from executive.errors import PluginError, UserError
from executive.jsonout import strict_json

if TYPE_CHECKING:
    from executive.datatypes import Features
    from executive.interfaces import FeatureExtractor


def make_extractor(name: str) -> FeatureExtractor:
    """The registered extractor ``name`` (``split-merge`` = ``split_merge``); UserError if none."""
    from executive.pluginmanager import load_catalog

    key = name.strip().replace("-", "_")
    catalog = load_catalog()
    try:
        cls = catalog.get("feature_extractor", key)
    except PluginError as exc:
        raise UserError(f"--extractor: {exc}") from None
    return cls()


def features(
    log_path: Annotated[Path, typer.Argument(metavar="LOG", help="CARMEN log or ROS bag.")],
    extractor: Annotated[
        str, typer.Option("--extractor", help="Feature extractor: roco or split-merge.")
    ] = "roco",
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object per scan.")] = False,
    fmt: Annotated[
        str | None, typer.Option("--format", help="Force the replay sensor (carmen, rosbag).")
    ] = None,
) -> None:
    """Stream the corridor features of every scan of LOG (one line per scan)."""
    import structlog

    from executive.cli.scans import open_sensor
    from executive.datalayer import DataLayer

    chosen = make_extractor(extractor)
    sensor = open_sensor(log_path, fmt)
    layer = DataLayer.for_sensor(sensor.metadata) if _has_metadata(sensor) else DataLayer()
    bound = structlog.get_logger().bind(layer="II", extractor=chosen.name)
    previous = None
    count = found = 0
    sensor.open()
    try:
        for scan in sensor.scans():
            processed = layer.process(scan, now_s=scan.stamp_s)
            result = chosen.extract(processed, previous=previous)
            previous = result
            count += 1
            found += int(result.corridor)
            record = features_record(result)
            if as_json:
                typer.echo(strict_json(record))
            else:
                typer.echo(_human(record))
    finally:
        sensor.close()
    bound.info("features_replayed", scans=count, corridors=found)


def _has_metadata(sensor: object) -> bool:
    try:
        return getattr(sensor, "metadata", None) is not None
    except Exception:  # a replay sensor may only know its metadata once opened
        return False


def _num(value: float | None, digits: int = 4) -> float | None:
    if value is None or not math.isfinite(value):
        return None
    return round(float(value), digits)


def _deg(value_rad: float) -> float | None:
    return _num(math.degrees(value_rad), 3) if math.isfinite(value_rad) else None


def features_record(result: Features) -> dict[str, Any]:
    """The ``--json`` object of one scan's features (degrees; ``null`` for nan)."""
    out: dict[str, Any] = {"stamp": result.stamp_s, "corridor": result.corridor}
    if not result.corridor:
        out["reason"] = result.reason
    out.update(
        width_m=_num(result.width_m),
        wall_orientation_deg=_deg(result.wall_orientation_rad),
        robot_orientation_deg=_deg(result.robot_orientation_rad),
        navigation_orientation_deg=_deg(result.navigation_orientation_rad),
        quality_m=_num(result.quality_m),
        landmarks=[
            {"type": str(lm.type), "x_m": _num(lm.x_m), "y_m": _num(lm.y_m),
             "extent_m": _num(lm.extent_m), "side": lm.side}
            for lm in result.landmarks
        ],
        obstacles=[
            {"x_m": _num(ob.x_m), "y_m": _num(ob.y_m), "extent_m": _num(ob.extent_m),
             "class": str(ob.cls), "right_gap_m": _num(ob.right_gap_m),
             "left_gap_m": _num(ob.left_gap_m)}
            for ob in result.obstacles
        ],
    )
    return out


def _human(record: dict[str, Any]) -> str:
    if not record["corridor"]:
        return f"{record['stamp']:.3f}  no corridor: {record['reason']}"
    return (
        f"{record['stamp']:.3f}  width {record['width_m']} m"
        f"  wall {record['wall_orientation_deg']}°"
        f"  nav {record['navigation_orientation_deg']}°  span {record['quality_m']} m"
        f"  landmarks {len(record['landmarks'])}  obstacles {len(record['obstacles'])}"
    )


def register(app: typer.Typer) -> None:
    """Add the ``features`` command to the ``scans`` app."""
    app.command("features")(features)
