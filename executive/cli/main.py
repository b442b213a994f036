"""The ``ariadne`` command: the one place where errors become exit codes.

User mistakes (:class:`executive.errors.UserError` and subclasses) print one line per problem
on stderr (``FILE:LINE[:COL]: message`` for files) and exit with status 2; run-time failures
exit with 1. No traceback reaches the user for an expected error.

Importing this module must stay cheap (``ariadne --help``): the command modules import numpy,
structlog, py_trees, YAML and the plugin catalog inside the commands that use them.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from executive.cli import (
    bench,
    building,
    fleet,
    mission,
    plan,
    plugins_cmd,
    scan_features,
    scans,
    simulate,
    survey,
)
from executive.errors import AriadneError, ConfigError, ConfigErrors
from executive.logs import close_logging, configure_logging

app = typer.Typer(
    name="ariadne",
    help="Mission executive for autonomous service robots in multistory buildings.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)
building.app.command("route")(plan.route_command)
building.app.command("survey")(survey.survey_command)
app.add_typer(building.app, name="building")
app.add_typer(plan.app, name="plan")
app.add_typer(mission.app, name="mission")
scan_features.register(scans.app)
app.add_typer(scans.app, name="scans")
app.command("plugins")(plugins_cmd.plugins)
app.command("bench")(bench.bench)
app.command("server")(fleet.server)
app.command("robot")(fleet.robot)
app.command("broker-logins")(fleet.broker_logins)
app.command("simulate")(simulate.simulate)


def _version(value: bool) -> None:
    if value:
        from executive import __version__  # reads the package metadata: only when asked

        typer.echo(f"ariadne {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version.")
    ] = False,
    log_json: Annotated[
        Path | None, typer.Option("--log-json", help="Append JSON log lines to FILE.")
    ] = None,
    log_level: Annotated[
        str, typer.Option("--log-level", help="debug, info, warning or error.")
    ] = "warning",
) -> None:
    """Mission executive for autonomous service robots in multistory buildings."""
    if log_level.lower() not in {"debug", "info", "warning", "error"}:
        raise typer.BadParameter(f"unknown log level {log_level!r}", param_hint="--log-level")
    configure_logging(level=log_level, json_path=log_json)


def report_error(error: AriadneError) -> int:
    """Print ``error`` as one line per problem on stderr; return its exit status."""
    if isinstance(error, ConfigErrors | ConfigError):
        typer.echo(str(error), err=True)
    else:
        typer.echo(f"ariadne: {error}", err=True)
    return error.exit_code


def main(argv: list[str] | None = None) -> None:
    """Run the command line with ``argv`` (default: ``sys.argv[1:]``) and exit."""
    # Typer handles its own usage errors (status 2) and exits; our errors propagate to here.
    try:
        app(args=argv, prog_name="ariadne")
    except AriadneError as error:
        sys.exit(report_error(error))
    except KeyboardInterrupt:
        sys.exit(130)
    finally:
        close_logging()
