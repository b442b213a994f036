"""End to end: a master control written from the VDA 5050 2.1 document (tests/fleet/
vda_master.py, no Ariadne code in it) drives ``ariadne robot --sim`` over Mosquitto.

Factsheet on request; an order whose base ends at a decision point with a horizon behind
it (the robot stops there and reports the horizon unreleased); an order update stitched at
the decision point (the robot drives on); pause and resume while driving; cancel. Not yet
here: a coded door passed without the master knowing the code (see docs/fleet.md).
"""

from __future__ import annotations

import math
import time
from typing import Any

import pytest

from tests.fleet.processes import Fleet, need_mosquitto
from tests.fleet.vda_master import Master

pytestmark = [pytest.mark.slow, pytest.mark.service]

START = "C2-T16"


def _door(fleet: Fleet, room: str) -> tuple[float, float]:
    """A point at ``room``'s door (the harness knows the building; the master gets
    numbers)."""
    place = fleet.building.find_place(room)
    corridor = fleet.building.corridor(place.corridor)
    side = 1.0 if place.side == "L" else -1.0
    return corridor.to_global(place.along_m, side * (corridor.width_m / 2 - 0.3))


@pytest.fixture(scope="module")
def setup(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """Two robots at the near end of the C2 wing (each in its own simulated building), a
    master for each: r1 drives the order tests, r2 the pause and cancel."""
    need_mosquitto()
    fleet = Fleet(tmp_path_factory.mktemp("master-e2e"))
    masters: dict[str, Master] = {}
    try:
        for serial in ("r1", "r2"):
            fleet.start_robot(serial, START)
        for serial in ("r1", "r2"):
            masters[serial] = Master("127.0.0.1", fleet.broker.port, "ariadne", serial)
            assert masters[serial].wait(
                lambda s: s.get("agvPosition", {}).get("positionInitialized"), 90.0), (
                f"{serial} never reported a known position")
        yield fleet, masters
    finally:
        for master in masters.values():
            master.close()
        fleet.close()


def _actions(state: dict[str, Any]) -> dict[str, str]:
    return {a["actionId"]: a["actionStatus"] for a in state["actionStates"]}


def test_factsheet_on_request(setup):  # type: ignore[no-untyped-def]
    _, masters = setup
    master = masters["r1"]
    assert master.connections and master.connections[-1] == "ONLINE"
    seen = len(master.factsheets)
    assert seen >= 1  # retained at start-up
    master.instant(("factsheetRequest", "f1"))
    assert master.wait(lambda s: _actions(s).get("f1") == "FINISHED", 20.0)
    deadline = time.monotonic() + 10.0
    while len(master.factsheets) <= seen and time.monotonic() < deadline:
        time.sleep(0.1)
    sheet = master.factsheets[-1]
    assert len(master.factsheets) > seen and sheet["serialNumber"] == "r1"
    kinds = {a["actionType"] for a in sheet["protocolFeatures"]["agvActions"]}
    assert {"pick", "drop", "cancelOrder", "startPause", "stopPause"} <= kinds


def test_base_horizon_and_an_order_update(setup):  # type: ignore[no-untyped-def]
    fleet, masters = setup
    master = masters["r1"]
    n0, n1, n2 = (_door(fleet, r) for r in ("C2-T16", "C2-T17", "C2-T18"))
    master.order("M-1", 0, [("n0", 0, *n0, True), ("n1", 2, *n1, True),
                            ("n2", 4, *n2, False)], [("e1", 1, True), ("e3", 3, False)])
    at_decision = master.wait(lambda s: s["orderId"] == "M-1" and s["lastNodeId"] == "n1"
                              and not s["driving"], 120.0)
    assert at_decision is not None, master.last_state()
    time.sleep(3.0)  # it stays at the decision point
    state = master.last_state()
    assert state is not None and state["lastNodeId"] == "n1"
    assert state["nodeStates"] == [{"nodeId": "n2", "sequenceId": 4, "released": False}]
    assert state["edgeStates"] == [{"edgeId": "e3", "sequenceId": 3, "released": False}]
    pos = state["agvPosition"]
    assert math.hypot(pos["x"] - n1[0], pos["y"] - n1[1]) < 1.5
    master.order("M-1", 1, [("n1", 2, *n1, True), ("n2", 4, *n2, True)], [("e3", 3, True)])
    done = master.wait(lambda s: s["orderUpdateId"] == 1 and s["lastNodeId"] == "n2"
                       and not s["nodeStates"], 120.0)
    assert done is not None, master.last_state()
    assert not [e for e in done["errors"] if e["errorType"].startswith("order")]


def test_pause_resume_and_cancel_while_driving(setup):  # type: ignore[no-untyped-def]
    fleet, masters = setup
    master = masters["r2"]
    # the whole way on this side of the wing's coded door 1 (at 8.5 m)
    n0, n1 = _door(fleet, "C2-T16"), _door(fleet, "C2-T12")
    master.order("M-2", 0, [("n0", 0, *n0, True), ("n1", 2, *n1, True)], [("e1", 1, True)])
    assert master.wait(lambda s: s["orderId"] == "M-2" and s["driving"], 60.0)
    master.instant(("startPause", "p1"))
    paused = master.wait(lambda s: s["paused"] and not s["driving"], 20.0)
    assert paused is not None
    time.sleep(2.0)
    later = master.last_state()
    assert later is not None and later["paused"]
    moved = math.hypot(later["agvPosition"]["x"] - paused["agvPosition"]["x"],
                       later["agvPosition"]["y"] - paused["agvPosition"]["y"])
    assert moved < 0.05
    master.instant(("stopPause", "p2"), ("cancelOrder", "c1"))  # before it arrives
    cancelled = master.wait(lambda s: _actions(s).get("c1") == "FINISHED"
                            and not s["nodeStates"], 30.0)
    last = master.last_state() or {}
    assert cancelled is not None, (last.get("actionStates"), last.get("nodeStates"),
                                   last.get("errors"))
    assert cancelled["orderId"] == "M-2"  # kept after a cancel (6.6.3)
    assert not cancelled["paused"] and _actions(cancelled)["p2"] == "FINISHED"
