"""``ariadne building``: check, summarise and export spatial databases.

Names and paths come from the building's files and may be hostile: everything printed
shows control characters escaped (:func:`~executive.errors.escape_controls`), and the
table title is plain text, never Rich markup.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated

import typer

from executive.errors import UserError, escape_controls
from executive.jsonout import strict_json

app = typer.Typer(
    help="Check, summarise and export buildings (spatial databases).", no_args_is_help=True
)

PathArg = Annotated[Path, typer.Argument(help="A building folder or its .sdb file.")]

# What json.dumps(ensure_ascii=False) leaves raw although a terminal acts on it: DEL, C1.
_JSON_RAW_CONTROLS = re.compile("[\x7f-\x9f]")


def _json_for_terminal(value: object) -> str:
    """``value`` as indented strict JSON, non-ASCII kept, with no raw control character."""
    text = strict_json(value, indent=2, ensure_ascii=False)
    return _JSON_RAW_CONTROLS.sub(lambda m: f"\\u{ord(m.group()):04x}", text)


@app.command()
def check(path: PathArg) -> None:
    """Parse and validate a building; print every problem as FILE:LINE: message."""
    from executive.spatialdb import building_summary, load_building

    building = load_building(path, check=True)
    summary = building_summary(building)
    source = escape_controls(str(building.source), one_line=True)
    typer.echo(
        f"{source}: ok ({summary['levels']} levels, {summary['corridors']} corridors, "
        f"{summary['rooms']} rooms, {summary['automatic_doors']} automatic doors)"
    )


@app.command()
def show(
    path: PathArg,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Summarise a building: levels, corridors, offices, doors, elevators, persons, area."""
    from executive.spatialdb import building_summary, load_building

    summary = building_summary(load_building(path, check=True))
    if as_json:
        typer.echo(_json_for_terminal(summary))
        return
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    console = Console()
    name = escape_controls(str(summary["name"]), one_line=True)
    table = Table("what", "count", title=Text(f"building {name}"))
    for key, value in summary.items():
        if key in {"name", "per_level"}:
            continue
        table.add_row(key, f"{value:,.1f}" if isinstance(value, float) else str(value))
    console.print(table)
    levels = Table("level", "z (m)", "corridors", "offices", "automatic doors", title="per level")
    for level in summary.get("per_level", []):
        levels.add_row(
            str(level["level"]),
            f"{level['z_m']:.2f}",
            str(level["corridors"]),
            str(level["offices"]),
            str(level["automatic_doors"]),
        )
    console.print(levels)


@app.command("export")
def export_(
    path: PathArg,
    fmt: Annotated[
        str, typer.Option("--format", "-f", help="Exporter name: gnuplot, svg, png, vrml, ...")
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder (created).")],
) -> None:
    """Export a building with an exporter plugin into the folder OUT."""
    from executive.pluginmanager import load_catalog
    from executive.spatialdb import load_building

    registry = load_catalog().registry("exporter")
    if fmt not in registry:
        raise UserError(f"unknown export format {fmt!r}; known: {', '.join(registry.names())}")
    building = load_building(path, check=True)
    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: exists and is not a folder")
    try:
        written = registry.get(fmt)().export(building, out)
    except OSError as exc:  # a folder we may not write, a full disk: the user's to fix
        where = exc.filename if exc.filename is not None else out
        raise UserError(f"{where}: cannot write the export: {exc.strerror or exc}") from None
    for target in written:
        typer.echo(escape_controls(str(target), one_line=True))
