"""``ariadne plan``: route queries and job dispatch (layer IV) from the command line.

``ariadne plan route BUILDING FROM TO`` prints the corridors, floors, doors, elevator rides,
the estimated time and the local planner's action list (never a code);
``ariadne plan jobs BUILDING JOBS.yaml --robots N`` schedules the jobs. :func:`route_command`
is the same route query for mounting as ``ariadne building route``. Planners and schedulers
come from the plugin catalog by name.
"""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Annotated, Any

import typer

from executive.errors import UserError
from executive.jsonout import strict_json

app = typer.Typer(help="Plan routes and schedule pickup-and-delivery jobs.",
                  no_args_is_help=True)

BuildingArg = Annotated[Path, typer.Argument(help="A building folder or its .sdb file.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object.")]


def _make(cls: type, **options: Any) -> Any:
    """Instantiate a plugin class with the options its constructor accepts."""
    accepted = inspect.signature(cls).parameters
    return cls(**{k: v for k, v in options.items() if k in accepted})


def plan_route(
    path: Path,
    start: str,
    goal: str,
    *,
    planner: str = "time-weighted",
    blocked_corridors: list[int] | None = None,
    blocked_doors: list[int] | None = None,
) -> dict[str, Any]:
    """The ``plan route --json`` object for a building file and two place names."""
    from executive.pluginmanager import load_catalog
    from executive.spatialdb import Topology, load_building

    building = load_building(path, check=True)
    catalog = load_catalog()
    routes = catalog.registry("route_planner")
    if planner not in routes:
        raise UserError(f"unknown route planner {planner!r}; known: {', '.join(routes.names())}")
    topology = Topology.from_building(building)
    s, g = building.find_place(start), building.find_place(goal)
    route = routes.get(planner)().plan(topology, s, g,
                                       blocked_corridors=blocked_corridors or (),
                                       blocked_doors=blocked_doors or ())
    local = catalog.registry("local_planner").get("corridor")()
    route = local.actions(building, route, goal=g)
    return {
        "from": s.name,
        "to": g.name,
        "planner": planner,
        "corridors": list(route.corridors),
        "floors": list(route.floors),
        "elevator_rides": route.elevator_rides,
        "doors": list(route.doors),
        "length_m": round(route.length_m, 3),
        "estimated_s": round(route.estimated_s, 2),
        "actions": [a.public() for a in route.actions],
        "advice": [{"corridor": v.corridor, "at_m": v.at_m, "until_m": v.until_m,
                    "advice": str(v.advice), "strength": v.strength} for v in route.advice],
    }


def _print_route(result: dict[str, Any], as_json: bool) -> None:
    if as_json:
        typer.echo(strict_json(result, indent=2, ensure_ascii=False))
        return
    typer.echo(f"{result['from']} -> {result['to']} ({result['planner']}): "
               f"{len(result['corridors'])} corridors, floors "
               f"{' -> '.join(map(str, result['floors']))}, {result['elevator_rides']} "
               f"elevator ride(s), doors {result['doors'] or 'none'}, "
               f"{result['length_m']:.1f} m, about {result['estimated_s']:.0f} s")
    for action in result["actions"]:
        extra = {k: v for k, v in action.items() if k not in ("corridor", "at_m", "action")}
        details = " ".join(f"{k}={v}" for k, v in extra.items() if v is not None)
        typer.echo(f"  corridor {action['corridor']:>4} at {action['at_m']:7.2f} m  "
                   f"{action['action']:<17} {details}")


@app.command("route")
def route(
    building: BuildingArg,
    start: Annotated[str, typer.Argument(metavar="FROM", help="Room, usage or person.")],
    goal: Annotated[str, typer.Argument(metavar="TO", help="Room, usage or person.")],
    planner: Annotated[str, typer.Option("--planner", help="Route planner name.")] = (
        "time-weighted"),
    block_corridor: Annotated[list[int] | None, typer.Option(
        "--block-corridor", help="Treat corridor N as blocked (repeatable).")] = None,
    block_door: Annotated[list[int] | None, typer.Option(
        "--block-door", help="Treat door N as blocked (repeatable).")] = None,
    as_json: JsonOpt = False,
) -> None:
    """Plan a route between two places: corridors, floors, doors, rides, time, actions."""
    _print_route(plan_route(building, start, goal, planner=planner,
                            blocked_corridors=block_corridor, blocked_doors=block_door),
                 as_json)


def route_command(
    path: BuildingArg,
    start: Annotated[str, typer.Argument(metavar="FROM", help="Room, usage or person.")],
    goal: Annotated[str, typer.Argument(metavar="TO", help="Room, usage or person.")],
    planner: Annotated[str, typer.Option("--planner", help="Route planner name.")] = (
        "time-weighted"),
    as_json: JsonOpt = False,
) -> None:
    """Plan a route between two places of a building (``ariadne building route``)."""
    _print_route(plan_route(path, start, goal, planner=planner), as_json)


def plan_jobs(
    path: Path,
    jobs_file: Path,
    *,
    robots: int,
    scheduler: str = "shortest-remain",
    explain: bool = False,
    preemptive: bool = False,
    time_limit_s: float = 10.0,
) -> dict[str, Any]:
    """The ``plan jobs --json`` object."""
    from executive.jobs import PlanningContext, default_robots, load_jobs
    from executive.pluginmanager import load_catalog
    from executive.spatialdb import Topology, load_building
    from executive.traveltime import TravelGraph

    if robots < 1:
        raise UserError(f"--robots must be at least 1, got {robots}")
    building = load_building(path, check=True)
    jobs = load_jobs(jobs_file)
    registry = load_catalog().registry("job_scheduler")
    if scheduler not in registry:
        raise UserError(f"unknown scheduler {scheduler!r}; known: {', '.join(registry.names())}")
    context = PlanningContext(building, TravelGraph(Topology.from_building(building)))
    instance = _make(registry.get(scheduler), explain=explain, preemptive=preemptive,
                     time_limit_s=time_limit_s)
    schedule = instance.schedule(jobs, default_robots(robots), context=context)
    result = schedule.to_json(explain=explain)
    result["scheduler"] = scheduler
    return result


@app.command("jobs")
def jobs_(
    building: BuildingArg,
    jobs_file: Annotated[Path, typer.Argument(metavar="JOBS.yaml", help="The jobs file.")],
    robots: Annotated[int, typer.Option("--robots", help="Number of robots.")] = 3,
    scheduler: Annotated[str, typer.Option(
        "--scheduler", help="shortest-remain or ortools (or a plugin's).")] = "shortest-remain",
    explain: Annotated[bool, typer.Option(
        "--explain", help="Say why each job went to its robot (cost terms).")] = False,
    preemptive: Annotated[bool, typer.Option(
        "--preemptive", help="shortest-remain: let a robot interrupt what it carries.")] = False,
    time_limit: Annotated[float, typer.Option(
        "--time-limit", help="ortools: search time limit in seconds.")] = 10.0,
    as_json: JsonOpt = False,
) -> None:
    """Schedule the jobs of JOBS.yaml on N robots; print assignments and the unassigned."""
    from executive.jobs import format_time

    result = plan_jobs(building, jobs_file, robots=robots, scheduler=scheduler,
                       explain=explain, preemptive=preemptive, time_limit_s=time_limit)
    if as_json:
        typer.echo(strict_json(result, indent=2, ensure_ascii=False))
        return
    for robot, stops in result["stops"].items():
        typer.echo(f"{robot}: {', '.join(result['assignments'][robot]) or '(no jobs)'}")
        for stop in stops:
            late = f"  LATE {stop['late_s']:.0f} s" if stop["late_s"] > 0 else ""
            typer.echo(f"  {stop['arrive']}  {stop['kind']:<9} {stop['job'] or '':<10} "
                       f"{stop['place']}{late}")
    for item in result["unassigned"]:
        typer.echo(f"unassigned: {item['reason']}")
    typer.echo(f"late: {', '.join(result['late']) or 'none'}; travel "
               f"{format_time(result['travel_s'])} ({result['travel_s']:.0f} s); compute "
               f"{result['compute_s'] * 1000:.1f} ms")
    if explain:
        for job_id, why in result.get("explain", {}).items():
            typer.echo(f"explain {job_id}: {why.get('why', why.get('robot'))} "
                       f"terms={why.get('terms')}")
