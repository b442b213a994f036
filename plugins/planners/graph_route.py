"""Route planners over the corridor topology: breadth-first and time-weighted.

- ``breadth-first`` (:class:`BreadthFirstRoutePlanner`): the paper's graph latitude search,
  O(n) in corridors: a 0-1 breadth-first search on the topology's CSR arrays where driving
  along a corridor or riding an elevator is one step and a link between corridors is free,
  so the route uses the fewest corridor passages.
- ``time-weighted`` (:class:`TimeWeightedRoutePlanner`): A* on travel time (corridor
  lengths at the nominal speed, door passages, elevator waits and rides, from
  :class:`~executive.traveltime.TravelGraph`). The heuristic is ALT: shortest times from a
  few landmark nodes, precomputed once per topology (farthest-point landmarks), give lower
  bounds by the triangle inequality that stay valid when corridors or doors are blocked at
  run time (blocking only lengthens routes), so routes stay optimal and a query touches
  little more than the nodes along its route.

Both attach the start and goal places (office doors) to the nearest branch points of their
corridors, avoid blocked corridors and doors given per query, cross floors through
elevator corridors and raise :class:`~executive.errors.PlanningError` naming the cut
(blocked corridors/doors, or the missing link) when the goal cannot be reached.
"""

from __future__ import annotations

import heapq
import math
from collections import deque
from collections.abc import Iterable
from typing import ClassVar

import numpy as np

from executive.datatypes import Route, RouteLeg
from executive.errors import PlanningError
from executive.hookspecs import hookimpl
from executive.interfaces import RoutePlanner
from executive.spatialdb.model import Place
from executive.spatialdb.topology import Topology
from executive.traveltime import Anchor, TravelGraph, TravelModel, explain_unreachable

INF = math.inf
_FAR = 1e12  # stands for "unreachable" in landmark tables (keeps |a - b| finite)


class _GraphPlanner(RoutePlanner):
    """Shared parts: preparation per topology, place attachment, route assembly."""

    def __init__(
        self,
        *,
        model: TravelModel | None = None,
        blocked_corridors: Iterable[int] = (),
        blocked_doors: Iterable[int] = (),
    ) -> None:
        self.model = model or TravelModel()
        self.blocked_corridors = frozenset(blocked_corridors)
        self.blocked_doors = frozenset(blocked_doors)
        self._prepared: tuple[Topology, TravelGraph] | None = None

    def graph(self, topology: Topology) -> TravelGraph:
        """The travel graph of ``topology`` (built once, then reused)."""
        if self._prepared is None or self._prepared[0] is not topology:
            self._prepared = (topology, TravelGraph(topology, self.model))
            self._prepare(self._prepared[1])
        return self._prepared[1]

    def _prepare(self, graph: TravelGraph) -> None:
        """Hook for per-topology precomputation."""

    def plan(
        self,
        topology: Topology,
        start: Place | str,
        goal: Place | str,
        *,
        blocked_corridors: Iterable[int] = (),
        blocked_doors: Iterable[int] = (),
    ) -> Route:
        """The route from ``start`` to ``goal`` (places or place names).

        ``blocked_corridors``/``blocked_doors`` add to the planner's own for this query.
        Raises PlanningError naming the cut when no route exists.
        """
        graph = self.graph(topology)
        s = start if isinstance(start, Place) else topology.building.find_place(start)
        g = goal if isinstance(goal, Place) else topology.building.find_place(goal)
        bc = self.blocked_corridors | frozenset(blocked_corridors)
        bd = self.blocked_doors | frozenset(blocked_doors)
        if s.corridor in bc or g.corridor in bc:
            raise PlanningError(explain_unreachable(graph, s, g, blocked_corridors=bc,
                                                    blocked_doors=bd))
        blocked = graph.blocked_edges(bc, bd) if (bc or bd) else frozenset()
        starts = graph.anchors(s, blocked_doors=bd)
        goals = graph.anchors(g, blocked_doors=bd)
        direct = graph.direct(s, g, blocked_doors=bd)
        found = self._search(graph, starts, goals, direct, blocked)
        if found is None:
            raise PlanningError(explain_unreachable(graph, s, g, blocked_corridors=bc,
                                                    blocked_doors=bd))
        return _assemble(graph, s, g, found)

    def _search(
        self, graph: TravelGraph, starts: list[Anchor], goals: list[Anchor],
        direct: Anchor | None, blocked: frozenset[int],
    ) -> tuple[Anchor | None, list[int], Anchor | None] | None:
        """``(start anchor, edge path, goal anchor)``; ``(None, [], None)`` = direct."""
        raise NotImplementedError


def _walk(parent: dict[int, tuple[int, int]], node: int) -> tuple[int, list[int]]:
    """The edges from the search root to ``node`` (and the root node)."""
    edges: list[int] = []
    while True:
        prev = parent.get(node)
        if prev is None:
            return node, edges[::-1]
        node, edge = prev
        edges.append(edge)


class TimeWeightedRoutePlanner(_GraphPlanner):
    """A* on travel time with landmark lower bounds (elevator waits, doors, lengths)."""

    name: ClassVar[str] = "time-weighted"

    landmarks: int = 8

    def _prepare(self, graph: TravelGraph) -> None:
        n = len(graph.indptr) - 1
        k = min(self.landmarks, n)
        tables: list[list[float]] = []
        if n:
            nearest = [INF] * n
            dist0, _, _ = graph.dijkstra([(0, 0.0, 0.0)])
            pick = max(range(n), key=lambda i: dist0[i] if dist0[i] < INF else -1.0)
            for _ in range(k):
                dist, _, _ = graph.dijkstra([(pick, 0.0, 0.0)])
                tables.append([d if d < INF else _FAR for d in dist])
                nearest = [min(a, b) for a, b in zip(nearest, dist, strict=True)]
                # Next landmark: the reachable node farthest from all chosen so far; nodes
                # another landmark does not reach start a new component.
                pick = max(range(n), key=lambda i: nearest[i] if nearest[i] < INF else 1e15)
        self._tables = tables
        self._lm = np.array(tables, dtype=np.float64).reshape(len(tables), n)

    def _search(self, graph, starts, goals, direct, blocked):  # type: ignore[no-untyped-def]
        best = direct.cost_s if direct is not None else INF
        best_end: tuple[int, Anchor] | None = None
        goal_at = {a.node: a for a in goals}
        if not goal_at and direct is None:
            return None
        tables = self._tables
        goal_lm = np.array([min((t[a.node] + a.cost_s for a in goals), default=_FAR)
                            for t in tables])
        # One vectorised pass for the lower bound of every node beats a per-node loop.
        hv: list[float] = (np.abs(self._lm - goal_lm[:, None]).max(axis=0).tolist()
                           if tables else [0.0] * (len(graph.indptr) - 1))

        dist: dict[int, float] = {}
        parent: dict[int, tuple[int, int]] = {}
        root: dict[int, Anchor] = {}
        heap: list[tuple[float, float, int]] = []
        for a in starts:
            if a.cost_s < dist.get(a.node, INF):
                dist[a.node] = a.cost_s
                root[a.node] = a
                heap.append((a.cost_s + hv[a.node], a.cost_s, a.node))
        heapq.heapify(heap)
        indptr, indices, eids, arc = graph.indptr, graph.indices, graph.edge_ids, graph.arc_cost_s
        pop, push = heapq.heappop, heapq.heappush
        while heap:
            f, d, u = pop(heap)
            if f >= best:
                break
            if d > dist[u]:
                continue
            end = goal_at.get(u)
            if end is not None and d + end.cost_s < best:
                best = d + end.cost_s
                best_end = (u, end)
            for k in range(indptr[u], indptr[u + 1]):
                e = eids[k]
                if e in blocked:
                    continue
                v = indices[k]
                nd = d + arc[k]
                if nd < dist.get(v, INF):
                    dist[v] = nd
                    parent[v] = (u, e)
                    root.pop(v, None)
                    push(heap, (nd + hv[v], nd, v))
        if best_end is None:
            return (None, [], None) if direct is not None else None
        node, end = best_end
        first, edges = _walk(parent, node)
        return (root[first], edges, end)


class BreadthFirstRoutePlanner(_GraphPlanner):
    """The paper's graph latitude search: fewest corridor passages, O(n) in corridors."""

    name: ClassVar[str] = "breadth-first"

    def _search(self, graph, starts, goals, direct, blocked):  # type: ignore[no-untyped-def]
        if direct is not None:
            return (None, [], None)
        goal_at = {a.node: a for a in goals}
        if not goal_at:
            return None
        topo = graph.topology
        link = [e.kind == "link" for e in topo.edges]
        steps: dict[int, int] = {}
        parent: dict[int, tuple[int, int]] = {}
        root: dict[int, Anchor] = {}
        queue: deque[int] = deque()
        for a in starts:
            if a.node not in steps:
                steps[a.node] = 0
                root[a.node] = a
                queue.append(a.node)
        indptr, indices, eids = graph.indptr, graph.indices, graph.edge_ids
        done: set[int] = set()
        while queue:
            u = queue.popleft()
            if u in done:
                continue
            done.add(u)
            if u in goal_at:
                first, edges = _walk(parent, u)
                return (root[first], edges, goal_at[u])
            su = steps[u]
            for k in range(indptr[u], indptr[u + 1]):
                e = eids[k]
                if e in blocked:
                    continue
                v = indices[k]
                w = 0 if link[e] else 1
                if su + w < steps.get(v, 1 << 60):
                    steps[v] = su + w
                    parent[v] = (u, e)
                    if w == 0:
                        queue.appendleft(v)
                    else:
                        queue.append(v)
        return None


def _assemble(
    graph: TravelGraph,
    start: Place,
    goal: Place,
    found: tuple[Anchor | None, list[int], Anchor | None],
) -> Route:
    """Turn a search result into a Route with one leg per corridor driven or ridden."""
    first, edges, last = found
    topo = graph.topology
    along = graph.node_along_m
    if first is None or last is None:
        seg = graph.direct(start, goal)
        assert seg is not None
        leg = RouteLeg(start.corridor, start.along_m, goal.along_m, start.floor)
        doors = tuple(d.number for d in seg.doors if d.number is not None)
        return Route(corridors=(start.corridor,), floors=(start.floor,), doors=doors,
                     length_m=seg.length_m, estimated_s=seg.cost_s, legs=(leg,))
    legs: list[RouteLeg] = []
    doors: list[int] = [d.number for d in first.doors if d.number is not None]
    cost = first.cost_s
    length = first.length_m
    rides = 0
    node = first.node
    cur = {"corridor": start.corridor, "from": start.along_m, "floor": start.floor,
           "entry": None}
    for k in edges:
        e = topo.edges[k]
        nxt = e.v if e.u == node else e.u
        cost += graph.edge_cost_s[k]
        if e.kind == "corridor":
            length += e.length_m
            ds = e.doors if e.u == node else tuple(reversed(e.doors))
            doors.extend(d.number for d in ds if d.number is not None)
        elif e.kind == "link":
            doors.extend(d.number for d in e.doors if d.number is not None)
            legs.append(RouteLeg(cur["corridor"], cur["from"], along[node], cur["floor"],
                                 exit_branch=topo.nodes[node][1], entry_branch=cur["entry"]))
            c2, b2 = topo.nodes[nxt]
            cur = {"corridor": c2, "from": along[nxt], "floor": int(topo.node_floor[nxt]),
                   "entry": b2}
        else:  # an elevator ride between two stops
            rides += 1
            legs.append(RouteLeg(e.corridor, 0.0, 0.0, int(topo.node_floor[node]),
                                 to_floor=int(topo.node_floor[nxt]),
                                 from_stop=topo.nodes[node][1], to_stop=topo.nodes[nxt][1],
                                 entry_branch=cur["entry"]))
            cur = {"corridor": e.corridor, "from": 0.0, "floor": int(topo.node_floor[nxt]),
                   "entry": topo.nodes[nxt][1], "ride": True}
        node = nxt
    cost += last.cost_s
    length += last.length_m
    doors.extend(d.number for d in reversed(last.doors) if d.number is not None)
    legs.append(RouteLeg(cur["corridor"], cur["from"], goal.along_m, cur["floor"],
                         entry_branch=cur["entry"]))
    # An elevator ride is one leg: drop the zero-length "legs" inside the car between the
    # link in and the ride.
    merged: list[RouteLeg] = []
    for leg in legs:
        if merged and leg.corridor == merged[-1].corridor and leg.to_floor is None \
                and merged[-1].to_floor is not None:
            continue
        if leg.to_floor is not None and merged and merged[-1].corridor == leg.corridor:
            merged.pop()
        merged.append(leg)
    floors: list[int] = []
    for leg in merged:
        for f in (leg.floor, leg.to_floor):
            if f is not None and (not floors or floors[-1] != f):
                floors.append(f)
    compact: list[int] = []
    for d in doors:
        if not compact or compact[-1] != d:
            compact.append(d)
    return Route(
        corridors=tuple(leg.corridor for leg in merged),
        floors=tuple(floors),
        doors=tuple(compact),
        elevator_rides=rides,
        length_m=length,
        estimated_s=cost,
        legs=tuple(merged),
    )


@hookimpl
def register_route_planners() -> list[type[RoutePlanner]]:
    """The breadth-first and time-weighted route planners."""
    return [BreadthFirstRoutePlanner, TimeWeightedRoutePlanner]
