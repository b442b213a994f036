"""``ariadne scans``: inspect laser logs and replay them through the data layer.

``info LOG [--json]`` prints the sensor, scan count, malformed lines, beams, field of view
and rate; ``replay LOG [--zones FILE] [--speed MPS] [--json]`` runs every scan through
:class:`executive.datalayer.DataLayer` and prints one JSON object per scan (or a summary).
The log format is picked from the name or content (``--format`` forces a sensor plugin);
the replay sensors come from the plugin catalog like any other sensor.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from executive.errors import UserError
from executive.jsonout import strict_json
from executive.paths import exists, is_dir

if TYPE_CHECKING:
    from executive.interfaces import Sensor

app = typer.Typer(
    name="scans",
    help="Inspect laser logs (CARMEN, ROS bags) and replay them through the data layer.",
    no_args_is_help=True,
)

CARMEN_SUFFIXES = (".log", ".log.gz", ".clf", ".clf.gz", ".carmen", ".carmen.gz")
ROSBAG_SUFFIXES = (".bag", ".db3", ".mcap")
_CARMEN_TAGS = (b"FLASER", b"ROBOTLASER1", b"ODOM", b"PARAM", b"RAWLASER", b"#")


def detect_format(path: Path) -> str:
    """The sensor plugin name for ``path``: ``carmen`` or ``rosbag``.

    By name first (``.log``, ``.log.gz``, ``.clf`` -> carmen; ``.bag``, ``.db3``,
    ``.mcap``, a folder with ``metadata.yaml`` -> rosbag), then by content. Raises
    UserError when the path is missing or the format cannot be told.
    """
    if not exists(path):
        raise UserError(f"{path}: no such file or folder")
    if is_dir(path):
        if (path / "metadata.yaml").is_file():
            return "rosbag"
        raise UserError(f"{path}: a folder that is not a ROS 2 bag (no metadata.yaml)")
    name = path.name.lower()
    if name.endswith(CARMEN_SUFFIXES):
        return "carmen"
    if name.endswith(ROSBAG_SUFFIXES):
        return "rosbag"
    import gzip

    try:
        with path.open("rb") as stream:
            head = stream.read(4096)
        if head[:2] == b"\x1f\x8b":
            with gzip.open(path, "rb") as stream:
                head = stream.read(4096)
    except (OSError, EOFError) as exc:
        raise UserError(f"{path}: cannot read: {exc}") from None
    if head.startswith(b"#ROSBAG"):
        return "rosbag"
    if any(line.lstrip().startswith(_CARMEN_TAGS) for line in head.splitlines()[:20]):
        return "carmen"
    raise UserError(f"{path}: cannot tell the log format; use --format carmen|rosbag")


def open_sensor(path: Path, fmt: str | None) -> Sensor:
    """Instantiate the replay sensor for ``path`` (``fmt`` names a sensor plugin)."""
    from executive.interfaces import Sensor
    from executive.pluginmanager import load_catalog

    if not exists(path):
        raise UserError(f"{path}: no such file or folder")
    name = fmt or detect_format(path)
    cls = load_catalog().get("sensor", name)
    try:
        sensor = cls(path=path)
    except TypeError:
        raise UserError(f"sensor {name!r} does not replay log files") from None
    if not isinstance(sensor, Sensor):
        raise UserError(f"sensor {name!r} is not a sensor")
    return sensor


def _number(value: float) -> float | None:
    """JSON-safe float: ``inf``/``nan`` become ``null``."""
    return float(value) if math.isfinite(value) else None


LogArg = Annotated[Path, typer.Argument(help="CARMEN log (.log, .log.gz, .clf) or ROS bag.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Machine-readable output.")]
FormatOpt = Annotated[
    str | None, typer.Option("--format", help="Force the replay sensor (carmen, rosbag).")
]


@app.command("info")
def info(log: LogArg, as_json: JsonOpt = False, fmt: FormatOpt = None) -> None:
    """Sensor, scan count, malformed lines, beams, field of view and rate of LOG."""
    sensor = open_sensor(log, fmt)
    with sensor:
        beams: Counter[int] = Counter()
        first = last = None
        count = 0
        for scan in sensor.scans():
            count += 1
            beams[scan.beams] += 1
            if first is None:
                first = scan.stamp_s
            last = scan.stamp_s
        meta = sensor.metadata
        malformed = int(getattr(sensor, "malformed_lines", 0))
    span = (last - first) if first is not None and last is not None else 0.0
    rate = (count - 1) / span if count > 1 and span > 0 else meta.rate_hz
    if not math.isfinite(rate):  # stamps a few ulp apart (a gap of 5e-324 s): no rate
        rate = meta.rate_hz
    result: dict[str, Any] = {
        "sensor": sensor.name,
        "model": meta.model,
        "scans": count,
        "malformed_lines": malformed,
        "beams": beams.most_common(1)[0][0] if beams else 0,
        "fov_deg": round(math.degrees(meta.fov_rad), 6),
        "rate_hz": round(float(rate), 6),
        "max_range_m": _number(meta.max_range_m),
    }
    stamp_mode = getattr(sensor, "stamp_mode", None)
    if stamp_mode is not None:
        result["stamps"] = stamp_mode
    if as_json:
        typer.echo(strict_json(result))
        return
    width = max(len(k) for k in result)
    for key, value in result.items():
        typer.echo(f"{key:<{width}}  {value}")


@app.command("replay")
def replay(
    log: LogArg,
    zones: Annotated[
        Path | None, typer.Option("--zones", help="YAML zones file (default: built-in zones).")
    ] = None,
    speed: Annotated[
        float, typer.Option("--speed", help="Commanded speed in m/s (switches zones).")
    ] = 0.0,
    as_json: JsonOpt = False,
    fmt: FormatOpt = None,
) -> None:
    """Run LOG through the data layer: one JSON object per scan with --json, else a summary."""
    from executive.datalayer import DataLayer, default_zones, load_zones  # numba: lazily

    zone_set = load_zones(zones) if zones is not None else default_zones()
    sensor = open_sensor(log, fmt)
    layer = DataLayer(zones=zone_set, speed_mps=speed)
    states: Counter[str] = Counter()
    by_zone: Counter[str] = Counter()
    nearest = math.inf
    count = 0
    with sensor:
        for scan in sensor.scans():
            verdict = layer.process(scan).verdict
            count += 1
            states[str(verdict.state)] += 1
            if verdict.zone is not None:
                by_zone[verdict.zone] += 1
            nearest = min(nearest, verdict.nearest_m)
            if as_json:
                typer.echo(strict_json({
                    "stamp": scan.stamp_s,
                    "sensor": scan.sensor,
                    "beams": scan.beams,
                    "valid_beams": verdict.valid_beams,
                    "zone": str(verdict.state),
                    "zone_name": verdict.zone,
                    "nearest_m": _number(verdict.nearest_m),
                    "cluster_length_m": round(verdict.cluster_length_m, 6),
                    "speed_limit_mps": verdict.speed_limit_mps,
                }))
        malformed = int(getattr(sensor, "malformed_lines", 0))
    if as_json:
        return
    typer.echo(f"log              {log}")
    typer.echo(f"sensor           {sensor.name}")
    typer.echo(f"zones            {zone_set.source} ({', '.join(zone_set.names)})")
    typer.echo(f"speed_mps        {speed}")
    typer.echo(f"scans            {count}")
    typer.echo(f"malformed_lines  {malformed}")
    for state in ("free", "warning", "protection"):
        share = 100.0 * states[state] / count if count else 0.0
        typer.echo(f"{state:<16} {states[state]:>7}  {share:5.1f} %")
    for name, hits in sorted(by_zone.items()):
        typer.echo(f"  zone {name:<10} {hits:>7}")
    typer.echo(f"nearest_m        {nearest:.3f}" if math.isfinite(nearest)
               else "nearest_m        none")
