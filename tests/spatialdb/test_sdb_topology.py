"""The corridor graph of the tiny building: edges, doors on edges, elevator edges, floors."""

from __future__ import annotations

import numpy as np
import pytest

from executive.spatialdb import Building, Topology


def test_tiny_topology(tiny: Building) -> None:
    topo = Topology.from_building(tiny)
    assert topo.node_count == 6  # corridor 1: 2, hall: 1, corridor 3: 1, elevator: 2
    by_kind: dict[str, list] = {}
    for e in topo.edges:
        by_kind.setdefault(e.kind, []).append(e)
    assert {k: len(v) for k, v in by_kind.items()} == {"corridor": 1, "link": 3, "elevator": 1}
    (inside,) = by_kind["corridor"]
    assert {topo.nodes[inside.u], topo.nodes[inside.v]} == {(1, 0), (1, 1)}
    assert inside.length_m == pytest.approx(9.0)
    assert inside.floor == 0
    (fire,) = inside.doors
    assert (fire.number, fire.type, fire.automatic) == (1, 13, True)
    assert fire.along_m == pytest.approx(8.5)
    (ride,) = by_kind["elevator"]
    assert ride.floors == (0, 1) and ride.floors_travelled == 1 and ride.floor is None
    lift_links = [e for e in by_kind["link"] if e.doors]
    assert sorted(d.number for e in lift_links for d in e.doors) == [2, 3]
    assert all(d.type == 14 for e in lift_links for d in e.doors)
    assert topo.node_floor[topo.node(3, 0)] == 1
    assert topo.node_floor[topo.node(9, 1)] == 1


def test_csr_matches_the_dict_view(tiny: Building) -> None:
    topo = Topology.from_building(tiny)
    for node in range(topo.node_count):
        lo, hi = topo.indptr[node], topo.indptr[node + 1]
        csr = sorted(zip(topo.indices[lo:hi].tolist(), topo.edge_ids[lo:hi].tolist(),
                         strict=True))
        assert csr == sorted(topo.adjacency.get(node, []))
    assert topo.indptr[-1] == 2 * len(topo.edges)
    assert not topo.indices.flags.writeable
    assert np.all(topo.weights_m >= 0)


def test_places_and_doors_between(tiny: Building) -> None:
    topo = Topology.from_building(tiny)
    assert topo.places["T-Post"] == (1, pytest.approx(6.65))
    assert [d.number for d in topo.doors_between(1, 0.0, 12.0)] == [1]
    assert topo.doors_between(1, 0.0, 8.0) == ()
    assert sorted(n for n, _ in topo.anchor(1, 5.0)) == [topo.node(1, 0), topo.node(1, 1)]


def test_robobench_graph_is_connected(robobench: Building) -> None:
    topo = Topology.from_building(robobench)
    seen, todo = {0}, [0]
    while todo:
        node = todo.pop()
        for other, _ in topo.adjacency.get(node, []):
            if other not in seen:
                seen.add(other)
                todo.append(other)
    assert len(seen) == topo.node_count
    rides = [e for e in topo.edges if e.kind == "elevator"]
    assert len(rides) == 6  # 2 elevators x 3 pairs of stops
