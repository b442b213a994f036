"""The Li & Lim PDPTW benchmark format, and building-based job instances.

Li & Lim instance files (``lc101.txt``, ``LC1_2_1.txt``, ...) are whitespace text::

    K Q S                                   # vehicles, capacity, speed
    0 x y 0 ET LT 0 0 0                      # task 0: the depot
    i x y demand ET LT service pickup delivery

A pickup has ``pickup == 0`` and names its delivery task; a delivery has ``delivery == 0``
and names its pickup (demand negative). Travel time is the Euclidean distance divided by
the speed. :func:`read_lilim` returns a :class:`LiLimInstance`;
:meth:`LiLimInstance.to_problem` turns it into a
:class:`~executive.jobs.DispatchProblem` for any scheduler plugin, so users can compare on
the standard instances they bring (we ship none: they are not ours to redistribute).

:func:`generate_jobs` makes reproducible building-based instances (the benchmark's
"robobench instances"): mail and parcel jobs between the rooms of a building, many from the
post room, with pickup windows spread over a working day.
"""

from __future__ import annotations

import random
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from executive.datatypes import Job
from executive.errors import ConfigError
from executive.jobs import DispatchProblem, RobotSpec
from executive.spatialdb.model import Building, Place
from executive.traveltime import TravelTable


@dataclass(frozen=True)
class LiLimTask:
    """One line of a Li & Lim file (the depot is task 0)."""

    index: int
    x: float
    y: float
    demand: float
    ready: float
    due: float
    service: float
    pickup: int
    delivery: int


@dataclass(frozen=True)
class LiLimInstance:
    """A Li & Lim PDPTW instance: vehicles, capacity, speed and tasks (``tasks[0]`` the
    depot); ``pairs`` lists ``(pickup task, delivery task)``."""

    name: str
    vehicles: int
    capacity: float
    speed: float
    tasks: tuple[LiLimTask, ...]
    pairs: tuple[tuple[int, int], ...]

    def travel_matrix(self) -> np.ndarray:
        """Euclidean travel times between all tasks."""
        xy = np.array([(t.x, t.y) for t in self.tasks], dtype=float)
        diff = xy[:, None, :] - xy[None, :, :]
        return np.sqrt((diff ** 2).sum(axis=2)) / self.speed

    def to_problem(self, *, vehicles: int | None = None) -> DispatchProblem:
        """The instance as a dispatch problem: one job per pair, robots at the depot.

        Demands become ``payload_kg`` and the capacity ``capacity_kg`` (units as in the
        file). The service time is the instance's common one (Li & Lim files use one
        value for all customers).
        """
        travel = self.travel_matrix()
        services = Counter(t.service for t in self.tasks[1:])
        service = services.most_common(1)[0][0] if services else 0.0
        n = len(self.tasks)
        table = TravelTable(
            labels=tuple(str(t.index) for t in self.tasks),
            travel_s=travel,
            elevator_s=np.zeros((n, n)),
            door_s=np.zeros((n, n)),
            floors=(0,) * n,
            service_s=service,
            places=tuple(Place(name=str(t.index), corridor=0, along_m=0.0)
                         for t in self.tasks),
        )
        jobs = []
        for p, d in self.pairs:
            tp, td = self.tasks[p], self.tasks[d]
            jobs.append(Job(id=f"{p}-{d}", pickup=str(p), delivery=str(d),
                            pickup_window_s=(tp.ready, tp.due),
                            delivery_window_s=(td.ready, td.due), payload_kg=tp.demand))
        count = vehicles or self.vehicles
        robots = [RobotSpec(name=f"v{i + 1}", capacity_kg=self.capacity, slots=10 ** 6,
                            drain_per_s=0.0, charge_s=0.0, battery=1.0, reserve=0.0)
                  for i in range(count)]
        return DispatchProblem(
            table=table,
            jobs=jobs,
            pickup=np.array([p for p, _ in self.pairs], dtype=np.int64),
            delivery=np.array([d for _, d in self.pairs], dtype=np.int64),
            robots=robots,
            robot_start=np.zeros(count, dtype=np.int64),
            charger=-1,
            refused=[],
            submitted=len(jobs),
        )


def read_lilim(path: str | Path) -> LiLimInstance:
    """Read a Li & Lim instance file; ``ConfigError`` (FILE:LINE) on a malformed line."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ConfigError(f"cannot read instance: {error.strerror}", path=path) from None
    return parse_lilim(text, path=str(path), name=path.stem)


def parse_lilim(text: str, *, path: str = "<lilim>", name: str = "instance") -> LiLimInstance:
    """Parse Li & Lim instance text (see the module docstring)."""
    lines = [(i + 1, line.split()) for i, line in enumerate(text.splitlines()) if line.strip()]
    if not lines:
        raise ConfigError("empty Li & Lim instance", path=path, line=1)
    first_line, head = lines[0]
    try:
        vehicles, capacity, speed = int(head[0]), float(head[1]), float(head[2])
    except (IndexError, ValueError):
        raise ConfigError("first line must be 'vehicles capacity speed'", path=path,
                          line=first_line) from None
    if vehicles < 1 or capacity <= 0 or speed <= 0:
        raise ConfigError("vehicles, capacity and speed must be positive", path=path,
                          line=first_line)
    tasks: list[LiLimTask] = []
    where: dict[int, int] = {}
    for number, fields in lines[1:]:
        if len(fields) != 9:
            raise ConfigError(f"a task line has 9 fields, this one {len(fields)}", path=path,
                              line=number)
        try:
            index = int(fields[0])
            values = [float(v) for v in fields[1:6]]
            pickup, delivery = int(fields[7]), int(fields[8])
            service = float(fields[6])
        except ValueError:
            raise ConfigError("task fields must be numbers", path=path, line=number) from None
        if index != len(tasks):
            raise ConfigError(f"task {index} out of order (expected {len(tasks)})", path=path,
                              line=number)
        if values[3] > values[4]:
            raise ConfigError(f"task {index}: time window ends before it starts", path=path,
                              line=number)
        where[index] = number
        tasks.append(LiLimTask(index, values[0], values[1], values[2], values[3], values[4],
                               service, pickup, delivery))
    if not tasks:
        raise ConfigError("no depot line", path=path, line=first_line)
    pairs: list[tuple[int, int]] = []
    for task in tasks[1:]:
        if task.pickup == 0 and task.delivery > 0:
            d = task.delivery
            if d >= len(tasks) or tasks[d].pickup != task.index:
                raise ConfigError(f"pickup {task.index} names delivery {d}, which does not "
                                  f"name it back", path=path, line=where[task.index])
            pairs.append((task.index, d))
        elif task.delivery == 0 and task.pickup > 0:
            p = task.pickup
            if p >= len(tasks) or tasks[p].delivery != task.index:
                raise ConfigError(f"delivery {task.index} names pickup {p}, which does not "
                                  f"name it back", path=path, line=where[task.index])
        else:
            raise ConfigError(f"task {task.index} is neither a pickup nor a delivery",
                              path=path, line=where[task.index])
    return LiLimInstance(name, vehicles, capacity, speed, tuple(tasks), tuple(pairs))


def write_lilim(instance: LiLimInstance) -> str:
    """The instance as Li & Lim text (for round trips and for building test files)."""
    out = [f"{instance.vehicles}\t{_n(instance.capacity)}\t{_n(instance.speed)}"]
    for t in instance.tasks:
        out.append("\t".join(str(v) for v in (
            t.index, _n(t.x), _n(t.y), _n(t.demand), _n(t.ready), _n(t.due), _n(t.service),
            t.pickup, t.delivery)))
    return "\n".join(out) + "\n"


def _n(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else repr(float(value))


# --------------------------------------------------------------------------- generator


def generate_jobs(
    building: Building,
    *,
    count: int,
    seed: int = 0,
    day_start_s: float = 8 * 3600.0,
    day_end_s: float = 17 * 3600.0,
    window_s: float = 3600.0,
    slack_s: float = 1800.0,
    post_share: float = 0.35,
    rooms: Sequence[str] | None = None,
) -> list[Job]:
    """``count`` reproducible pickup-and-delivery jobs between the rooms of ``building``.

    A share ``post_share`` of the jobs start at the post room (if the building has one);
    the rest go between random rooms. Pickup windows open uniformly over the working day
    and last ``window_s``; the delivery window opens with the pickup window and closes
    ``slack_s`` after it. Payloads 0.1-3 kg; every tenth job has priority 1.
    """
    rng = random.Random(seed)
    names = list(rooms) if rooms is not None else sorted(
        d for d, (_, o) in building.offices_by_designator.items()
        if o.usage in ("office", "post", "kitchen", "meeting"))
    if len(names) < 2:
        raise ValueError("the building needs at least two rooms for jobs")
    post = [d for d, (_, o) in building.offices_by_designator.items() if o.usage == "post"]
    jobs = []
    for i in range(count):
        if post and rng.random() < post_share:
            pickup = post[0]
            delivery = rng.choice([n for n in names if n != pickup])
        else:
            pickup, delivery = rng.sample(names, 2)
        if pickup == delivery:
            delivery = names[(names.index(pickup) + 1) % len(names)]
        start = rng.uniform(day_start_s, max(day_start_s, day_end_s - window_s))
        jobs.append(Job(
            id=f"J{i + 1}",
            pickup=pickup,
            delivery=delivery,
            pickup_window_s=(round(start), round(start + window_s)),
            delivery_window_s=(round(start), round(start + window_s + slack_s)),
            priority=1 if i % 10 == 9 else 0,
            payload_kg=round(rng.uniform(0.1, 3.0), 1),
            source="schedule",
        ))
    return jobs

