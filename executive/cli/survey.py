"""``ariadne building survey LOG --corridor N``: a corridor's walls from a recorded ride.

:func:`survey_command` is the command function; the lead mounts it on the ``building``
group. LOG is a CARMEN log (plain or gzip; e.g. one written by
:func:`executive.localization.survey.record_ride`) replayed through the ``carmen`` sensor
plugin from the catalog; each scan's odometry pose places it. The corridor named must exist
in the building (its ``<Corridor>`` line gives the frame); the surveyed corridor section is
printed or written to OUT.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from executive.errors import UserError
from executive.paths import exists


def survey_command(
    log_path: Annotated[Path, typer.Argument(metavar="LOG", help="A CARMEN log of the ride.")],
    corridor: Annotated[int, typer.Option("--corridor", help="Number of the corridor driven.")],
    building_path: Annotated[Path, typer.Option(
        "--building", help="The building folder or .sdb file.")] = Path("buildings/robobench"),
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", help="Write the corridor section here (default: print it).")] = None,
) -> None:
    """Survey corridor N's right and left walls from a ride; print its section."""
    from executive.localization.survey import corridor_section, survey_corridor
    from executive.pluginmanager import load_catalog
    from executive.spatialdb import load_building

    if not exists(log_path):
        raise UserError(f"{log_path}: no such log file")
    building = load_building(building_path, check=True)
    if not building.has_corridor(corridor):
        raise UserError(f"{building.source}: there is no corridor {corridor}")
    sensor = load_catalog().get("sensor", "carmen")(path=log_path)
    with sensor:
        rides = [([scan], scan.odometry) for scan in sensor.scans() if scan.odometry is not None]
    if not rides:
        raise UserError(f"{log_path}: no scans with odometry poses")
    text = corridor_section(survey_corridor(building, corridor, rides))
    if out is None:
        typer.echo(text, nl=False)
    else:
        out.write_text(text, encoding="utf-8")
        typer.echo(f"{out}: corridor {corridor} surveyed from {len(rides)} scans")
