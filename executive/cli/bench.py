"""``ariadne bench NAME``: run a registered benchmark and print its figures."""

from __future__ import annotations

import os
import platform
from typing import Annotated, Any

import typer

from executive.errors import UserError
from executive.jsonout import strict_json


def machine_info() -> dict[str, Any]:
    """What the figures were measured on."""
    import numpy as np

    return {
        "python": platform.python_version(),
        "implementation": platform.python_implementation(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "numpy": np.__version__,
    }


def bench(
    name: Annotated[str | None, typer.Argument(help="Benchmark name; omit to list them.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    quick: Annotated[
        bool, typer.Option("--quick", help="A small smoke run; figures are not the reported ones.")
    ] = False,
) -> None:
    """Run benchmark NAME and print its figures (--json: bench, figures, machine)."""
    from executive.pluginmanager import load_catalog

    registry = load_catalog().registry("benchmark")
    if name is None:
        for entry in registry.entries():
            typer.echo(f"{entry.name}\t{entry.cls.describe()}")  # type: ignore[attr-defined]
        return
    if name not in registry:
        raise UserError(f"unknown benchmark {name!r}; known: {', '.join(registry.names())}")
    figures = registry.get(name)().run(quick=quick)
    result = {"bench": name, "figures": figures, "machine": machine_info()}
    if quick:
        result["quick"] = True
    if as_json:
        typer.echo(strict_json(result, indent=2))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table("figure", "value", title=f"ariadne bench {name}" + (" (quick)" if quick else ""))
    for key, value in figures.items():
        table.add_row(key, f"{value:,.4g}" if isinstance(value, float) else str(value))
    Console().print(table)
