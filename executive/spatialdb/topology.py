"""The topological map: the corridor graph for scheduling and route planning.

Nodes are branch points ``(corridor, branch)``. Edges are of three kinds:

- ``"corridor"``: between consecutive branch points of one (non-elevator) corridor, with
  the length along the corridor in metres, the floor, and the passage doors (types 12, 13,
  15) located between them;
- ``"link"``: between two linked branch points (length 0), with a door standing in the
  opening (e.g. the elevator door, type 14) if there is one;
- ``"elevator"``: between every pair of stops of an elevator (type 2) corridor, with the
  floors it joins and the number of floors travelled (length 0: a ride is timed, not
  driven).

Adjacency is kept twice: CSR arrays (``indptr``, ``indices``, ``edge_ids``, ``weights_m``)
for fast searches and a dict view (``adjacency``). No route search lives here.
"""

from __future__ import annotations

import bisect
from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from executive.spatialdb.model import Building, Corridor

#: A branch point this close (metres, along) to a door's span counts as "at" the door.
_AT_DOOR_M = 0.05


@dataclass(frozen=True)
class DoorOnEdge:
    """A door passed on an edge: its corridor, number (``None`` if it has none), type,
    position along its corridor, wall side and whether the robot opens it by code."""

    corridor: int
    number: int | None
    type: int
    along_m: float
    side: str
    automatic: bool


@dataclass(frozen=True)
class Edge:
    """An undirected edge between node indices ``u`` and ``v``.

    ``kind`` is ``"corridor"``, ``"link"`` or ``"elevator"``; ``corridor`` the corridor it
    runs in (for a link: the corridor of ``u``; for an elevator: the elevator);
    ``length_m`` the driven length (0 for links and elevator rides); ``floors`` the level(s)
    it touches (one for corridor and link edges, ``(from, to)`` for a ride);
    ``floors_travelled`` ``abs(to - from)`` for a ride, else 0.
    """

    u: int
    v: int
    kind: str
    corridor: int
    length_m: float
    doors: tuple[DoorOnEdge, ...] = ()
    floors: tuple[int, ...] = ()
    floors_travelled: int = 0

    @property
    def floor(self) -> int | None:
        """The edge's floor for corridor and link edges, ``None`` for an elevator ride."""
        return self.floors[0] if self.kind != "elevator" and self.floors else None


def _door(corridor: Corridor, side: str, e) -> DoorOnEdge:  # type: ignore[no-untyped-def]
    return DoorOnEdge(corridor.number, e.door_number, e.type, e.centre_m, side,
                      13 <= e.type <= 15)


class Topology:
    """The corridor graph of a building; build with :meth:`from_building`.

    Node ``i`` is branch point ``nodes[i] = (corridor, branch)``; per-node arrays
    ``node_corridor``, ``node_branch``, ``node_along_m``, ``node_floor`` and ``node_xyz_m``
    (N, 3). ``edges`` is the edge list; CSR: the neighbours of node ``i`` are
    ``indices[indptr[i]:indptr[i+1]]`` via edges ``edge_ids[...]`` of length
    ``weights_m[...]``. ``places`` maps every room designator to ``(corridor, along_m)`` of
    its door (or middle).
    """

    def __init__(self, building: Building) -> None:
        self.building = building
        nodes: list[tuple[int, int]] = []
        along: list[float] = []
        floors: list[int] = []
        xyz: list[tuple[float, float, float]] = []
        index: dict[tuple[int, int], int] = {}
        corridor_nodes: dict[int, list[int]] = {}
        for c in building.corridors:
            if c.number in corridor_nodes:
                continue  # duplicate numbers: validation reports them; the first wins
            ids = []
            for b, point in enumerate(c.branch_points):
                key = (c.number, b)
                index[key] = len(nodes)
                ids.append(len(nodes))
                nodes.append(key)
                along.append(point[0])
                g = c.branch_global(b)
                xyz.append(g)
                floors.append(building.level_of_z(g[2]))
            ids.sort(key=lambda i: along[i])
            corridor_nodes[c.number] = ids
        self.nodes = nodes
        self.node_index = index
        self.corridor_nodes = corridor_nodes
        self.node_corridor = np.array([n[0] for n in nodes], dtype=np.int64)
        self.node_branch = np.array([n[1] for n in nodes], dtype=np.int64)
        self.node_along_m = np.array(along, dtype=np.float64)
        self.node_floor = np.array(floors, dtype=np.int64)
        self.node_xyz_m = np.array(xyz, dtype=np.float64).reshape(-1, 3)
        self._passage: dict[int, tuple[list[float], list[DoorOnEdge]]] = {}

        edges: list[Edge] = []
        for c in building.corridors:
            ids = corridor_nodes.get(c.number) or []
            if not ids or building.corridor(c.number) is not c:
                continue
            if c.is_elevator:
                for i in range(len(ids)):
                    for j in range(i + 1, len(ids)):
                        a, b = ids[i], ids[j]
                        fa, fb = floors[a], floors[b]
                        edges.append(Edge(a, b, "elevator", c.number, 0.0, (),
                                          (fa, fb), abs(fb - fa)))
                continue
            for a, b in zip(ids, ids[1:], strict=False):
                edges.append(Edge(a, b, "corridor", c.number, abs(along[b] - along[a]),
                                  self.doors_between(c.number, along[a], along[b]),
                                  (floors[a],)))
        for c in building.corridors:
            for link in c.branches:
                u = index.get((c.number, link.branch))
                v = index.get((link.corridor, link.other_branch))
                if u is None or v is None or u > v or index.get(nodes[u]) != u:
                    continue  # each symmetric pair once; dangling links are skipped
                back = building.corridor(link.corridor).link(link.other_branch) \
                    if building.has_corridor(link.corridor) else None
                if u != v and (back is None or (back.corridor, back.other_branch)
                               != (c.number, link.branch)):
                    continue
                doors = self._doors_at(c, link.branch) + self._doors_at(
                    building.corridor(link.corridor), link.other_branch)
                edges.append(Edge(u, v, "link", c.number, 0.0, doors, (floors[u],)))
        self.edges = tuple(edges)

        n = len(nodes)
        ends = np.array([(e.u, e.v) for e in edges], dtype=np.int64).reshape(-1, 2)
        src = np.concatenate([ends[:, 0], ends[:, 1]])
        dst = np.concatenate([ends[:, 1], ends[:, 0]])
        eid = np.concatenate([np.arange(len(edges)), np.arange(len(edges))])
        order = np.argsort(src, kind="stable")
        self.indices = dst[order]
        self.edge_ids = eid[order]
        lengths = np.array([e.length_m for e in edges], dtype=np.float64)
        self.weights_m = lengths[self.edge_ids] if len(edges) else np.zeros(0)
        self.indptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(src, minlength=n), out=self.indptr[1:])
        for array in (self.indices, self.edge_ids, self.weights_m, self.indptr,
                      self.node_corridor, self.node_branch, self.node_along_m,
                      self.node_floor, self.node_xyz_m):
            array.setflags(write=False)
        adjacency: dict[int, list[tuple[int, int]]] = defaultdict(list)
        for k, e in enumerate(edges):
            adjacency[e.u].append((e.v, k))
            adjacency[e.v].append((e.u, k))
        self.adjacency = dict(adjacency)
        self.places: dict[str, tuple[int, float]] = {}
        for designator, (corridor, office) in building.offices_by_designator.items():
            place = building.place_of_office(corridor, office, name=designator)
            self.places[designator] = (place.corridor, place.along_m)

    @classmethod
    def from_building(cls, building: Building) -> Topology:
        """The corridor graph of ``building`` (see the module docstring)."""
        return cls(building)

    # ------------------------------------------------------------------ queries

    @property
    def node_count(self) -> int:
        """Number of nodes."""
        return len(self.nodes)

    def node(self, corridor: int, branch: int) -> int:
        """The node index of branch ``branch`` of corridor ``corridor`` (KeyError if none)."""
        return self.node_index[(corridor, branch)]

    def neighbours(self, node: int) -> list[tuple[int, Edge]]:
        """``(neighbour node, edge)`` pairs of ``node``."""
        return [(v, self.edges[k]) for v, k in self.adjacency.get(node, [])]

    def anchor(self, corridor: int, along_m: float) -> list[tuple[int, float]]:
        """The nodes of ``corridor`` with the distance along the corridor to each.

        A planner attaches a place (e.g. an office door) as a temporary node with these
        edges; :meth:`doors_between` gives the doors on them.
        """
        return [(i, abs(float(self.node_along_m[i]) - along_m))
                for i in self.corridor_nodes.get(corridor, [])]

    def doors_between(self, corridor: int, a_m: float, b_m: float) -> tuple[DoorOnEdge, ...]:
        """Passage doors (12, 13, 15) of ``corridor`` whose middle lies between ``a_m`` and
        ``b_m`` along it, in the order met going from ``a_m`` to ``b_m``."""
        if corridor not in self._passage:
            c = self.building.corridor(corridor)
            doors = sorted((_door(c, s, e) for s, e in c.doors() if e.type in (12, 13, 15)),
                           key=lambda d: d.along_m)
            self._passage[corridor] = ([d.along_m for d in doors], doors)
        keys, doors = self._passage[corridor]
        lo, hi = min(a_m, b_m), max(a_m, b_m)
        found = doors[bisect.bisect_left(keys, lo):bisect.bisect_right(keys, hi)]
        return tuple(found if a_m <= b_m else reversed(found))

    def _doors_at(self, c: Corridor, branch: int) -> tuple[DoorOnEdge, ...]:
        if not 0 <= branch < len(c.branch_points):
            return ()
        along, lateral, _ = c.branch_points[branch]
        if abs(lateral) < c.width_m / 2 - 1e-6:
            return ()  # a branch inside the corridor (an end), not through a wall
        side = "L" if lateral > 0 else "R"
        return tuple(
            _door(c, side, e) for e in c.wall(side).elements
            if 12 <= e.type <= 15
            and e.position_m - _AT_DOOR_M <= along <= e.end_m + _AT_DOOR_M
        )
