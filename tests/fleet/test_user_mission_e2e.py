"""A user's own mission end to end: written into a missions folder, served by
``ariadne server --missions DIR`` over Mosquitto, requested through ``POST /api/missions``,
run by an ``ariadne robot --sim --missions DIR`` process as its mission tree.

The building's elevator 30 controller is out of service (it refuses every request), so the
parcel round (tests/data/missions/users/parcel.yaml) must take elevator 31 to level 2 and
come back to the post room; the server's run record says so node by node.
"""

from __future__ import annotations

from typing import Any

import pytest

from tests.conftest import DATA
from tests.fleet.hub import validate_all
from tests.fleet.processes import Fleet, need_mosquitto

pytestmark = [pytest.mark.slow, pytest.mark.service]

PARCEL = DATA / "missions" / "users" / "parcel.yaml"


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> Any:
    need_mosquitto()
    folder = tmp_path_factory.mktemp("user-mission")
    missions = folder / "my-missions"
    missions.mkdir()
    (missions / "parcel.yaml").write_text(PARCEL.read_text(encoding="utf-8"),
                                          encoding="utf-8")
    f = Fleet(folder)
    try:
        for device in f.devices:
            if device.kind == "elevator" and device.number == 30:
                device.out_of_service = True
        f.start_server("--missions", str(missions))
        f.start_robot("p1", "post", "--missions", str(missions))
        assert f.wait(lambda: f.robots_online() == {"p1"}, 90.0), f.robots_online()
        yield f
    finally:
        f.close()


def test_a_mission_request_naming_an_unknown_person_is_refused(fleet):  # type: ignore[no-untyped-def]
    r = fleet.post("/api/missions", {"mission": "parcel.yaml",
                                     "parameters": {"recipient": "Nobody, Nemo"}}, "bad-1")
    assert r.status_code == 422
    [refusal] = r.json()["detail"]  # the document's ValidationError shape
    message = refusal["msg"]
    assert "recipient" in message and "Nobody, Nemo" in message and "\n" not in message
    r = fleet.post("/api/missions", {"mission": "no_such.yaml", "parameters": {}}, "bad-2")
    assert r.status_code == 422 and "no_such.yaml" in r.json()["detail"][0]["msg"]


def test_the_parcel_mission_runs_through_the_server_with_the_other_elevator(fleet, vda_schema):  # type: ignore[no-untyped-def]
    r = fleet.post("/api/missions", {"mission": "parcel.yaml",
                                     "parameters": {"recipient": "Meier, Katharina"}}, "p-1")
    assert r.status_code == 201, r.text
    job_id = r.json()["id"]
    again = fleet.post("/api/missions", {"mission": "parcel.yaml",
                                         "parameters": {"recipient": "Meier, Katharina"}},
                       "p-1")
    assert again.status_code == 200 and again.json()["id"] == job_id  # idempotent

    def ended() -> bool:
        return fleet.job(job_id)["state"] in ("delivered", "failed")

    assert fleet.wait(ended, 420.0), fleet.job(job_id)
    assert fleet.job(job_id)["state"] == "delivered", fleet.job(job_id)
    [run] = fleet.get(f"/api/runs?job={job_id}").json()["runs"]
    assert run["mission"] == "parcel.yaml" and run["robot"] == "p1"
    assert run["status"] == "succeeded" and run["parameters"]["recipient"] == "Meier, Katharina"
    assert run["started_s"] < run["ended_s"] < run["started_s"] + 3600.0  # one clock
    nodes = [(e["node"].rsplit("/", 1)[-1], e["status"]) for e in run["events"]
             if e["type"] == "missionNode"]
    assert ("via elevator 30", "failure") in nodes
    assert ("via elevator 31", "success") in nodes
    assert ("wait for the recipient", "success") in nodes  # she is in today
    assert nodes[-2:] == [("back to the post room", "success"), ("parcel round", "success")]
    # what went over the broker: one order with a runMission action naming the user's file
    orders = [p for t, p in fleet.messages if t == "uagv/v2/ariadne/p1/order"
              and p.get("orderId", "").startswith(job_id)]
    assert orders
    actions = [a for o in orders for n in o["nodes"] for a in n["actions"]]
    assert [a["actionType"] for a in actions] == ["runMission"]
    params = {p["key"]: p["value"] for p in actions[0]["actionParameters"]}
    assert params["mission"] == "parcel.yaml"
    validate_all([(t, p) for t, p in fleet.messages if t.startswith("uagv/v2/ariadne/p1")],
                 vda_schema)
