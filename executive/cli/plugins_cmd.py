"""``ariadne plugins``: list every installed plugin class."""

from __future__ import annotations

from typing import Annotated

import typer

from executive.jsonout import strict_json


def plugins(
    as_json: Annotated[bool, typer.Option("--json", help="Print a JSON list.")] = False,
) -> None:
    """List every plugin: layer, kind, name, distribution, module."""
    from executive.pluginmanager import load_catalog

    entries = [entry.as_json() for entry in load_catalog().entries()]
    if as_json:
        typer.echo(strict_json(entries, indent=2))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table("layer", "kind", "name", "distribution", "module", title="Ariadne plugins")
    for entry in entries:
        table.add_row(*(entry[k] for k in ("layer", "kind", "name", "distribution", "module")))
    console = Console()
    if not console.is_terminal:
        console.width = 160  # a pipe or a file: don't truncate module names
    console.print(table)
