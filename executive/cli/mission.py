"""``ariadne mission``: check, show, list behaviours, export / import BT.CPP v4 XML, machines.

The lead mounts :data:`app` as ``ariadne mission``; errors propagate as
:class:`executive.errors.AriadneError` to ``executive.cli.main``, which prints them (one
``FILE:LINE:COL: message`` line per problem) and exits 2. ``python -m executive.cli.mission``
runs the same app stand-alone with the same error handling.

py_trees, YAML and the mission loader are imported inside the commands, so that ``ariadne
--help`` does not load them; the option enums stay here because typer reads them at start.
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from executive.errors import ConfigError, ConfigErrors, UserError
from executive.jsonout import strict_json

if TYPE_CHECKING:
    import py_trees

app = typer.Typer(
    name="mission",
    help="Mission files: check, show, behaviours, export/import BT.CPP XML, mode machines.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)


class ShowFormat(StrEnum):
    """Output formats of ``mission show``."""

    ascii = "ascii"
    dot = "dot"
    svg = "svg"


class MachinesFormat(StrEnum):
    """Output formats of ``mission machines``."""

    dot = "dot"


@app.command("check")
def check(
    files: Annotated[list[Path], typer.Argument(help="Mission files to validate.")],
    building_path: Annotated[Path | None, typer.Option(
        "--building", help="Also check every place, elevator, door, floor and corridor the "
        "files name against this building (a folder or .sdb).")] = None,
) -> None:
    """Validate mission (or schedule) files; print every problem as FILE:LINE:COL: message."""
    from executive.missions.loader import check_mission, unique_errors
    from executive.missions.registry import BehaviourRegistry
    from executive.missions.schedules import check_schedule, is_schedule

    building = None
    if building_path is not None:
        from executive.spatialdb import load_building

        building = load_building(building_path)
    registry = BehaviourRegistry.from_catalog()
    errors: list[ConfigError] = []
    for path in files:
        if is_schedule(path):
            found = check_schedule(path, registry=registry)
        else:
            found = check_mission(path, registry=registry)
        errors.extend(found)
        if building is not None and not found:
            from executive.missions.building_check import check_file_against_building

            errors.extend(check_file_against_building(path, building, registry=registry))
    if errors:
        raise ConfigErrors(unique_errors(errors))
    typer.echo(f"{len(files)} file{'s' if len(files) != 1 else ''} ok")


def _tree(path: Path) -> py_trees.behaviour.Behaviour:
    from executive.missions.build import build_tree
    from executive.missions.loader import load_mission
    from executive.missions.registry import BehaviourRegistry

    registry = BehaviourRegistry.from_catalog()
    return build_tree(load_mission(path, registry=registry), registry=registry)


@app.command("show")
def show(
    file: Annotated[Path, typer.Argument(help="Mission file.")],
    fmt: Annotated[ShowFormat, typer.Option("--format", help="ascii, dot or svg.")] =
    ShowFormat.ascii,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Write to FILE.")] = None,
) -> None:
    """Draw the mission tree (py_trees display): ASCII, Graphviz DOT, or SVG via `dot`."""
    import shutil
    import subprocess

    import py_trees

    root = _tree(file)
    if fmt == ShowFormat.ascii:
        text = py_trees.display.ascii_tree(root)
    else:
        text = py_trees.display.dot_tree(root).to_string() if _has_pydot() else _dot(root)
        if fmt == ShowFormat.svg:
            dot = shutil.which("dot")
            if dot is None:
                raise UserError("--format svg needs Graphviz 'dot' on PATH; install graphviz "
                                "or use --format dot")
            text = subprocess.run([dot, "-Tsvg"], input=text, capture_output=True, text=True,
                                  check=True).stdout
    if output is not None:
        output.write_text(text, encoding="utf-8")
    else:
        typer.echo(text)


def _has_pydot() -> bool:
    try:
        import pydot  # noqa: F401
    except ImportError:
        return False
    return True


def _dot(root: py_trees.behaviour.Behaviour) -> str:
    """DOT of a py_trees tree without pydot: shapes as py_trees draws them."""
    import py_trees

    shapes = {
        py_trees.composites.Sequence: ("box", "orange"),
        py_trees.composites.Selector: ("octagon", "cyan"),
        py_trees.composites.Parallel: ("parallelogram", "gold"),
    }
    lines = ["digraph mission {", "  graph [fontname=\"times-roman\"]; node [style=filled];"]
    ids: dict[int, str] = {}

    def visit(node: py_trees.behaviour.Behaviour) -> None:
        ident = f"n{len(ids)}"
        ids[id(node)] = ident
        shape, colour = next(((s, c) for cls, (s, c) in shapes.items() if isinstance(node, cls)),
                             ("ellipse", "gray") if not node.children else ("box", "ghostwhite"))
        label = node.name.replace('"', r"\"")
        lines.append(f'  {ident} [label="{label}", shape={shape}, fillcolor={colour}];')
        for child in node.children:
            visit(child)
            lines.append(f"  {ident} -> {ids[id(child)]};")

    visit(root)
    lines.append("}")
    return "\n".join(lines) + "\n"


@app.command("behaviours")
def behaviours(
    as_json: Annotated[bool, typer.Option("--json", help="Print a JSON list.")] = False,
) -> None:
    """List the leaf behaviour types with their parameters and docs."""
    from executive.missions.registry import BehaviourRegistry

    specs = BehaviourRegistry.from_catalog().specs()
    if as_json:
        typer.echo(strict_json([s.as_json() for s in specs], indent=2))
        return
    for spec in specs:
        params = ", ".join(
            f"{p.name}: {p.type_text}" + ("" if p.required else f" = {p.default!r}")
            for p in spec.parameters
        )
        typer.echo(f"{spec.name}({params})\n    {spec.doc}\n    [{spec.plugin}]")


class ExportFormat(StrEnum):
    """Output formats of ``mission export``."""

    btcpp_xml = "btcpp-xml"


@app.command("export")
def export(
    file: Annotated[Path, typer.Argument(help="Mission file.")],
    fmt: Annotated[ExportFormat, typer.Option("--format", help="btcpp-xml.")] =
    ExportFormat.btcpp_xml,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Write to FILE.")] = None,
) -> None:
    """Export a mission (and the missions it includes) as BehaviorTree.CPP v4 XML (Groot2)."""
    from executive.missions.btcpp import export_btcpp
    from executive.missions.loader import load_mission
    from executive.missions.registry import BehaviourRegistry

    registry = BehaviourRegistry.from_catalog()
    text = export_btcpp(load_mission(file, registry=registry), registry=registry)
    if output is not None:
        output.write_text(text, encoding="utf-8")
    else:
        typer.echo(text, nl=False)


@app.command("import")
def import_(
    file: Annotated[Path, typer.Argument(help="BehaviorTree.CPP v4 XML file.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Mission YAML to write.")],
    force: Annotated[bool, typer.Option("--force", help="Overwrite differing subtree files.")]
    = False,
) -> None:
    """Import BT.CPP v4 XML that uses known behaviour types as mission YAML (+ subtrees)."""
    from executive.missions.btcpp import write_imported
    from executive.missions.loader import check_mission
    from executive.missions.registry import BehaviourRegistry

    registry = BehaviourRegistry.from_catalog()
    written = write_imported(file, output, registry=registry, force=force)
    errors = check_mission(output, registry=registry)
    if errors:
        raise ConfigErrors(errors)
    typer.echo("wrote " + ", ".join(str(p) for p in written))


@app.command("machines")
def machines(
    fmt: Annotated[MachinesFormat, typer.Option("--format", help="dot.")] = MachinesFormat.dot,
) -> None:
    """Draw the mode state machines (drive, elevator, door, docking) as Graphviz DOT."""
    from executive.modes import machines_dot

    typer.echo(machines_dot(), nl=False)


def main(argv: list[str] | None = None) -> None:
    """Run this app stand-alone with the same error handling as ``ariadne``."""
    import sys

    from executive.cli.main import report_error
    from executive.errors import AriadneError
    from executive.logs import configure_logging

    configure_logging(level="warning")
    try:
        app(args=argv, prog_name="ariadne mission")
    except AriadneError as error:
        sys.exit(report_error(error))


if __name__ == "__main__":
    main()
