"""``ariadne simulate [SCENARIO]``: the main job — a day of a robot fleet, faster than real time.

The lead mounts :func:`simulate` as a command (``app.command("simulate")(simulate.simulate)``).
With no scenario it runs ``missions/scenarios/working_day.yaml``. While it runs, a progress
bar shows the simulated time, the jobs done and every robot's state (``--no-progress`` hides
it); then a summary table, and the path of the report. The run folder holds
``report.json``, ``events.jsonl``, ``plots/`` (SVG and PNG per floor), ``gnuplot/`` and
``vrml/``. A bad scenario is one ``FILE:LINE:COL: message`` line per problem, exit 2.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

if TYPE_CHECKING:
    from rich.table import Table


def simulate(
    scenario: Annotated[
        Path | None,
        typer.Argument(help="Scenario YAML (default: missions/scenarios/working_day.yaml)."),
    ] = None,
    seed: Annotated[
        int | None, typer.Option("--seed", help="Override the scenario's seed.")
    ] = None,
    out: Annotated[
        Path, typer.Option("--out", help="Run folder for report.json, events.jsonl, plots.")
    ] = Path("runs/latest"),
    speed: Annotated[
        float | None,
        typer.Option("--speed", help="Simulated seconds per wall second (default: flat out)."),
    ] = None,
    no_progress: Annotated[
        bool, typer.Option("--no-progress", help="Do not show the progress bar.")
    ] = False,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="Skip the plots.")] = False,
) -> None:
    """Simulate SCENARIO and write the run folder (report.json, events.jsonl, plots)."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from executive.jobs import format_time
    from executive.simulation.run import run_simulation
    from executive.simulation.scenario import default_scenario_path, load_scenario

    if speed is not None and not speed > 0:
        raise typer.BadParameter("must be positive", param_hint="--speed")
    path = scenario or default_scenario_path()
    loaded = load_scenario(path)
    if seed is not None:
        loaded = loaded.with_seed(seed)
    console = Console(stderr=True)
    if no_progress:
        report, report_path = run_simulation(loaded, out_dir=out, speed=speed,
                                             plots=not no_plots)
    else:
        with Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                      TextColumn("{task.fields[clock]}"), TextColumn("{task.fields[jobs]}"),
                      TextColumn("{task.fields[robots]}"), TimeElapsedColumn(),
                      console=console, transient=True) as bar:
            task = bar.add_task(loaded.name, total=loaded.duration_s, clock="", jobs="",
                                robots="")

            def show(p: Any) -> None:
                states = " ".join(f"{name}:{state}" for name, state in p.robots.items())
                bar.update(task, completed=p.now_s - p.start_s, clock=format_time(p.now_s),
                           jobs=f"jobs {p.done}/{p.submitted}", robots=states)

            report, report_path = run_simulation(loaded, out_dir=out, speed=speed,
                                                 progress=show, plots=not no_plots)
    Console().print(summary_table(report))
    for entry in report["failed_reasons"]:
        typer.echo(f"failed {entry['job']}: {entry['reason']}")
    typer.echo(f"report: {report_path}")


def summary_table(report: dict[str, Any]) -> Table:
    """The end-of-run table: jobs, distances, rides, doors, charges, incidents, faults."""
    from rich.table import Table

    from executive.jobs import format_time

    jobs = report["jobs"]
    table = Table("what", "value", title=f"simulation {report['scenario']} (seed "
                                        f"{report['seed']})")
    rows = [
        ("jobs submitted", jobs["submitted"]),
        ("jobs delivered", jobs["delivered"]),
        ("jobs late", jobs["late"]),
        ("jobs failed", jobs["failed"]),
        ("jobs pending", jobs["pending"]),
        *_mission_rows(report),
        ("distance driven (m)", f"{report['distance_m']:,.1f}"),
        ("elevator rides", report["elevator_rides"]),
        ("door passages", report["door_passages"]),
        ("charges", report["charges"]),
        ("incidents", report["incidents"]),
        ("faults injected", report["faults"]["injected"]),
        ("faults recovered", report["faults"]["recovered"]),
        ("simulated", format_time(report["sim_seconds"])),
        ("wall seconds", f"{report['wall_seconds']:.1f}"),
    ]
    if report.get("realtime_factor"):
        rows.append(("real-time factor", f"{report['realtime_factor']:,.0f}x"))
    for what, value in rows:
        table.add_row(what, str(value))
    for finding in report.get("findings", ()):
        table.add_row("finding", f"{finding['time']} {finding['robot']}: {finding['what']}")
    return table


def _mission_rows(report: dict[str, Any]) -> list[tuple[str, Any]]:
    """Mission requests and runs, when the scenario had any beside the jobs."""
    requests = report.get("mission_requests") or {}
    if not requests.get("submitted"):
        return []
    runs = [m for m in report.get("missions", ()) if m.get("purpose") == "mission"]
    failed = [m for m in runs if m["status"] == "failed"]
    return [("missions requested", requests["submitted"]),
            ("missions done", requests["delivered"]),
            ("mission runs failed", len(failed))]
