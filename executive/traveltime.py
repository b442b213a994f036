"""Travel-time estimates over the corridor topology, for schedulers and route costs.

A :class:`TravelModel` holds the nominal figures (driving speed, elevator wait and per-floor
travel, door passage); a :class:`TravelGraph` turns a :class:`~executive.spatialdb.Topology`
into per-arc costs in seconds on its CSR arrays, split into the components a dispatcher
explains (driving, elevator, doors), and runs the shortest-time search every planner shares.
:func:`travel_table` gives the place-to-place matrix the job schedulers work on.

Costs of an edge of the topology:

- ``corridor``: length / speed, plus ``door_passage_s`` per automatic door (13, 15) and
  ``manual_door_s`` per manual passage door (12) on it;
- ``link``: ``door_passage_s`` per door standing in the opening (e.g. the elevator door);
- ``elevator``: ``elevator_wait_s + elevator_board_s + elevator_per_floor_s * floors``.

Blocked corridors and doors (at run time: a cleaning crew, a jammed fire door) remove the
edges they touch. Door numbers are building-wide (the ``door N`` of ``<Codes>``).
"""

from __future__ import annotations

import bisect
import heapq
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from executive.spatialdb.model import Place
from executive.spatialdb.topology import DoorOnEdge, Topology

INF = math.inf


@dataclass(frozen=True)
class TravelModel:
    """Nominal timing figures of a robot in the building.

    ``speed_mps`` is the mean driving speed in corridors; an elevator ride costs
    ``elevator_wait_s`` (waiting for the car) + ``elevator_board_s`` (line-tracking in and
    out) + ``elevator_per_floor_s`` per floor; an automatic door ``door_passage_s``; a
    manual passage door ``manual_door_s`` (someone must hold it); ``service_s`` is spent at
    every pickup and delivery (handing the item over).
    """

    speed_mps: float = 0.6
    elevator_wait_s: float = 45.0
    elevator_board_s: float = 12.0
    elevator_per_floor_s: float = 5.0
    door_passage_s: float = 8.0
    manual_door_s: float = 20.0
    service_s: float = 30.0

    def __post_init__(self) -> None:
        if not self.speed_mps > 0:
            raise ValueError(f"speed_mps must be positive, got {self.speed_mps}")

    def door_cost_s(self, doors: Iterable[DoorOnEdge]) -> float:
        """Passage time of the given doors (office doors, type 11, are never passed)."""
        total = 0.0
        for door in doors:
            if door.automatic:
                total += self.door_passage_s
            elif door.type == 12:
                total += self.manual_door_s
        return total

    def ride_s(self, floors_travelled: int) -> float:
        """Time of one elevator ride over ``floors_travelled`` floors, waiting included."""
        return (self.elevator_wait_s + self.elevator_board_s
                + self.elevator_per_floor_s * floors_travelled)


@dataclass(frozen=True)
class Anchor:
    """How a place joins the graph: node ``node`` at ``cost_s`` (``door_s`` of it doors)."""

    node: int
    cost_s: float
    door_s: float
    doors: tuple[DoorOnEdge, ...]
    length_m: float


class TravelGraph:
    """Per-arc travel times on a topology's CSR arrays, with blocking and searches.

    ``arc_cost_s[k]`` is the time of arc ``k`` (``indices[k]`` reached from its row node);
    ``edge_cost_s``, ``edge_elevator_s`` and ``edge_door_s`` are per edge. Lists, not
    arrays: the searches run in Python and list indexing is several times faster.
    """

    def __init__(self, topology: Topology, model: TravelModel | None = None) -> None:
        self.topology = topology
        self.model = model or TravelModel()
        m = self.model
        cost: list[float] = []
        elevator: list[float] = []
        door: list[float] = []
        for e in topology.edges:
            d = m.door_cost_s(e.doors)
            if e.kind == "elevator":
                ride = m.ride_s(e.floors_travelled)
                cost.append(ride + d)
                elevator.append(ride)
            else:
                cost.append(e.length_m / m.speed_mps + d)
                elevator.append(0.0)
            door.append(d)
        self.edge_cost_s = cost
        self.edge_elevator_s = elevator
        self.edge_door_s = door
        self.indptr: list[int] = topology.indptr.tolist()
        self.indices: list[int] = topology.indices.tolist()
        self.edge_ids: list[int] = topology.edge_ids.tolist()
        self.arc_cost_s = [cost[k] for k in self.edge_ids]
        self.node_along_m: list[float] = topology.node_along_m.tolist()
        self.node_corridor: list[int] = topology.node_corridor.tolist()
        # Which edges a blocked corridor or door removes.
        self._corridor_edges: dict[int, set[int]] = {}
        self._door_edges: dict[int, set[int]] = {}
        for k, e in enumerate(topology.edges):
            for node in (e.u, e.v):
                self._corridor_edges.setdefault(self.node_corridor[node], set()).add(k)
            self._corridor_edges.setdefault(e.corridor, set()).add(k)
            for dd in e.doors:
                if dd.number is not None:
                    self._door_edges.setdefault(dd.number, set()).add(k)
        self._sorted_nodes = {
            c: (ids, [self.node_along_m[i] for i in ids])
            for c, ids in topology.corridor_nodes.items()
        }

    # ------------------------------------------------------------------ blocking

    def blocked_edges(
        self, blocked_corridors: Iterable[int] = (), blocked_doors: Iterable[int] = ()
    ) -> frozenset[int]:
        """Edge indices removed by the blocked corridors and doors."""
        out: set[int] = set()
        for c in blocked_corridors:
            out |= self._corridor_edges.get(c, set())
        for d in blocked_doors:
            out |= self._door_edges.get(d, set())
        return frozenset(out)

    # ------------------------------------------------------------------ places

    def anchors(
        self, place: Place, *, blocked_doors: frozenset[int] = frozenset()
    ) -> list[Anchor]:
        """The nodes a place reaches directly: the nearest branch point on either side of
        it along its corridor (fewer at a corridor end), skipping blocked doors."""
        entry = self._sorted_nodes.get(place.corridor)
        if not entry:
            return []
        ids, keys = entry
        i = bisect.bisect_left(keys, place.along_m)
        picks = {j for j in (i - 1, i) if 0 <= j < len(ids)}
        if i < len(ids) and keys[i] == place.along_m:
            picks = {i}
        out = []
        for j in sorted(picks):
            node = ids[j]
            out.append(self._segment(place.corridor, place.along_m, keys[j], node, blocked_doors))
        return [a for a in out if a is not None]

    def _segment(
        self, corridor: int, a_m: float, b_m: float, node: int, blocked_doors: frozenset[int]
    ) -> Anchor | None:
        doors = self.topology.doors_between(corridor, a_m, b_m)
        if any(d.number in blocked_doors for d in doors if d.number is not None):
            return None
        d_s = self.model.door_cost_s(doors)
        length = abs(b_m - a_m)
        return Anchor(node, length / self.model.speed_mps + d_s, d_s, doors, length)

    def direct(
        self, start: Place, goal: Place, *, blocked_doors: frozenset[int] = frozenset()
    ) -> Anchor | None:
        """Driving straight along one corridor from ``start`` to ``goal`` (``None`` if they
        are on different corridors or a blocked door stands between). ``node`` is -1."""
        if start.corridor != goal.corridor or start.corridor not in self._sorted_nodes:
            return None
        return self._segment(start.corridor, start.along_m, goal.along_m, -1, blocked_doors)

    # ------------------------------------------------------------------ searches

    def dijkstra(
        self, seeds: Sequence[tuple[int, float, float]], blocked: frozenset[int] = frozenset()
    ) -> tuple[list[float], list[float], list[float]]:
        """Shortest times from the seeds ``(node, initial_s, initial_door_s)`` to every node.

        Returns ``(time_s, elevator_s, door_s)`` per node (``inf`` where unreachable); the
        components are those of the chosen (shortest-time) path.
        """
        n = len(self.indptr) - 1
        dist = [INF] * n
        elev = [0.0] * n
        door = [0.0] * n
        heap: list[tuple[float, int]] = []
        for node, t, d0 in seeds:
            if t < dist[node]:
                dist[node] = t
                door[node] = d0
                heapq.heappush(heap, (t, node))
        indptr, indices, eids, arc = self.indptr, self.indices, self.edge_ids, self.arc_cost_s
        e_el, e_do = self.edge_elevator_s, self.edge_door_s
        pop, push = heapq.heappop, heapq.heappush
        while heap:
            d, u = pop(heap)
            if d > dist[u]:
                continue
            for k in range(indptr[u], indptr[u + 1]):
                e = eids[k]
                if e in blocked:
                    continue
                v = indices[k]
                nd = d + arc[k]
                if nd < dist[v]:
                    dist[v] = nd
                    elev[v] = elev[u] + e_el[e]
                    door[v] = door[u] + e_do[e]
                    push(heap, (nd, v))
        return dist, elev, door


@dataclass(frozen=True)
class TravelTable:
    """Place-to-place travel times for a dispatcher: ``travel_s[i, j]`` from place ``i`` to
    place ``j`` (``inf`` if unreachable), with its elevator and door components.

    ``labels[i]`` names place ``i``; ``floors[i]`` its level. The time excludes the
    service time at the places (``service_s``).
    """

    labels: tuple[str, ...]
    travel_s: np.ndarray
    elevator_s: np.ndarray
    door_s: np.ndarray
    floors: tuple[int, ...] = ()
    service_s: float = 0.0
    places: tuple[Place, ...] = field(default=(), repr=False)

    @property
    def size(self) -> int:
        """Number of places."""
        return len(self.labels)

    def index(self, label: str) -> int:
        """The index of the place labelled ``label`` (KeyError if absent)."""
        return self.labels.index(label)


def place_key(place: Place) -> tuple[int, float]:
    """Two places at one door are the same stop."""
    return (place.corridor, round(place.along_m, 3))


def travel_table(graph: TravelGraph, places: Sequence[Place]) -> TravelTable:
    """The travel matrix between ``places`` (one Dijkstra per place, on the whole graph).

    Places sharing a door share a row; the diagonal is 0.
    """
    n = len(places)
    travel = np.full((n, n), INF)
    elevator = np.zeros((n, n))
    door = np.zeros((n, n))
    anchors = [graph.anchors(p) for p in places]
    by_key: dict[tuple[int, float], int] = {}
    for i, p in enumerate(places):
        key = place_key(p)
        if key in by_key:
            j = by_key[key]
            travel[i], elevator[i], door[i] = travel[j], elevator[j], door[j]
            continue
        by_key[key] = i
        dist, elev, dr = graph.dijkstra([(a.node, a.cost_s, a.door_s) for a in anchors[i]])
        for j, q in enumerate(places):
            best, best_e, best_d = INF, 0.0, 0.0
            for a in anchors[j]:
                t = dist[a.node] + a.cost_s
                if t < best:
                    best, best_e, best_d = t, elev[a.node], dr[a.node] + a.door_s
            straight = graph.direct(p, q)
            if straight is not None and straight.cost_s <= best:
                best, best_e, best_d = straight.cost_s, 0.0, straight.door_s
            travel[i, j], elevator[i, j], door[i, j] = best, best_e, best_d
    for i in range(n):
        travel[i, i] = 0.0
        elevator[i, i] = door[i, i] = 0.0
    return TravelTable(
        labels=tuple(p.name for p in places),
        travel_s=travel,
        elevator_s=elevator,
        door_s=door,
        floors=tuple(p.floor for p in places),
        service_s=graph.model.service_s,
        places=tuple(places),
    )


def explain_unreachable(
    graph: TravelGraph,
    start: Place,
    goal: Place,
    *,
    blocked_corridors: Iterable[int] = (),
    blocked_doors: Iterable[int] = (),
) -> str:
    """Say why no route joins ``start`` to ``goal``: the blocked corridors and doors on the
    border of the part reachable from ``start`` (the cut), or the missing link."""
    bc, bd = frozenset(blocked_corridors), frozenset(blocked_doors)
    where = (f"from {start.name!r} (corridor {start.corridor}, floor {start.floor}) "
             f"to {goal.name!r} (corridor {goal.corridor}, floor {goal.floor})")
    if goal.corridor in bc:
        return f"no route {where}: corridor {goal.corridor} (the goal's) is blocked"
    if start.corridor in bc:
        return f"no route {where}: corridor {start.corridor} (the start's) is blocked"
    blocked = graph.blocked_edges(bc, bd)
    anchors = graph.anchors(start, blocked_doors=bd)
    dist, _, _ = graph.dijkstra([(a.node, 0.0, 0.0) for a in anchors], blocked)
    reached = {i for i, d in enumerate(dist) if d < INF}
    cut_corridors: set[int] = set()
    cut_doors: set[int] = set()
    topo = graph.topology
    for k in blocked:
        e = topo.edges[k]
        if (e.u in reached) == (e.v in reached):
            continue
        for c in (e.corridor, graph.node_corridor[e.u], graph.node_corridor[e.v]):
            if c in bc:
                cut_corridors.add(c)
        for d in e.doors:
            if d.number is not None and d.number in bd:
                cut_doors.add(d.number)
    # Blocked doors between the start (or goal) and its anchors cut as well.
    for place in (start, goal):
        for d in topo.doors_between(place.corridor, 0.0, math.inf):
            if d.number in bd:
                cut_doors.add(d.number)
    if cut_corridors or cut_doors:
        parts = []
        if cut_corridors:
            parts.append("blocked corridor" + ("s " if len(cut_corridors) > 1 else " ")
                         + ", ".join(str(c) for c in sorted(cut_corridors)))
        if cut_doors:
            parts.append("blocked door" + ("s " if len(cut_doors) > 1 else " ")
                         + ", ".join(str(d) for d in sorted(cut_doors)))
        return f"no route {where}: the cut is {' and '.join(parts)}"
    corridors = sorted({graph.node_corridor[i] for i in reached})
    floors = sorted({int(topo.node_floor[i]) for i in reached})
    shown = ", ".join(str(c) for c in corridors[:12]) + (" ..." if len(corridors) > 12 else "")
    return (f"no route {where}: missing link: the corridors reachable from the start "
            f"({shown}; floor{'s' if len(floors) > 1 else ''} "
            f"{', '.join(map(str, floors)) or 'none'}) have no link to corridor {goal.corridor}")
