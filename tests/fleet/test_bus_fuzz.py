"""10,000 hostile MQTT payloads at the mission server and a robot process, then a job.

Deep nesting, huge strings, wrong types, topics of the wrong shape, spoofed serials (a
valid state of robot ``evil`` on r1's topic), bytes that are not JSON: nothing escapes a
callback, the server knows only the real robot afterwards, every payload that reached a
server handler is counted as dropped in the figures ``/api/health`` reports, and the fleet
still delivers a job.
"""

from __future__ import annotations

import json
import random
from typing import Any

import pytest
import structlog
from structlog.testing import capture_logs

from executive.datatypes import JobState
from executive.fleet import vda5050, vdamission
from executive.fleet.bus import MAX_PAYLOAD_BYTES
from tests.fleet.test_robot_process import Rig

PAYLOADS = 10_000
SERVER_TOPICS = ("state", "connection", "factsheet")
ROBOT_TOPICS = ("order", "instantActions")


def _hostile(rng: random.Random, rig: Rig) -> tuple[str, bytes, bool]:
    """One hostile message: (topic, payload, whether the server's handlers receive it)."""
    evil = vda5050.HeaderFactory(manufacturer="ariadne", serial="evil")
    kind = rng.randrange(7)
    leaf = rng.choice(SERVER_TOPICS + ROBOT_TOPICS)
    topic = f"uagv/v2/ariadne/r1/{leaf}"
    if kind == 0:  # deep nesting
        depth = rng.choice([33, 200, 5_000, 100_000])
        data = (b"[" * depth + b"]" * depth) if rng.random() < 0.5 else (
            b'{"a":' * depth + b"1" + b"}" * depth)
    elif kind == 1:  # huge strings, some over the size limit
        size = rng.choice([10_000, 200_000, MAX_PAYLOAD_BYTES + 10])
        data = json.dumps({"headerId": 1, "serialNumber": "x" * size}).encode()
    elif kind == 2:  # wrong types in an otherwise real message
        message: dict[str, Any] = vda5050.build_state(evil, vda5050.RobotStateReport())
        field, value = rng.choice([("batteryState", "full"), ("driving", "yes"),
                                   ("nodeStates", {"a": 1}), ("headerId", -1),
                                   ("errors", "🙂" * 50), ("timestamp", None)])
        message[field] = value
        message["serialNumber"] = "r1"
        data = json.dumps(message).encode()
    elif kind == 3:  # topics of the wrong shape: nobody subscribed receives them
        topic = rng.choice(["uagv/v2/ariadne/r1/state/extra", "uagv/v1/ariadne/r1/state",
                            "uagv/v2/ariadne/r1/unknown", "ariadne/v1/devices/door/x"])
        data = b"{}"
    elif kind == 4:  # a valid message of robot "evil" on r1's topics (spoofed)
        leaf = rng.choice(SERVER_TOPICS)
        topic = f"uagv/v2/ariadne/r1/{leaf}"
        built = {"state": lambda: vda5050.build_state(evil, vda5050.RobotStateReport(
                     x_m=1.0, y_m=1.0)),
                 "connection": lambda: vda5050.build_connection(evil, "ONLINE"),
                 "factsheet": lambda: vdamission.build_factsheet(evil)}[leaf]()
        data = json.dumps(built).encode()
    elif kind == 5:  # not JSON, not UTF-8, not an object
        data = rng.choice([b"\xff\xfe\x00garbage", b"{not json", b"[1, 2, 3]", b"42",
                           b"null", b'"text"', bytes(rng.randrange(256) for _ in range(64))])
    else:  # a real message's keys with random values
        data = json.dumps({k: rng.choice([None, 0, "", [], {}, True])
                           for k in ("headerId", "timestamp", "version", "manufacturer",
                                     "serialNumber", "orderId", "actions")}).encode()
    received = topic.count("/") == 4 and topic.rsplit("/", 1)[1] in SERVER_TOPICS \
        and topic.startswith("uagv/v2/")
    return topic, data, received


@pytest.mark.slow
def test_ten_thousand_hostile_payloads_and_the_fleet_still_delivers(building, tmp_path):  # type: ignore[no-untyped-def]
    rig = Rig(building, tmp_path)
    try:
        rng = random.Random(5050)
        server_bus = rig.server.bus
        before = server_bus.dropped + rig.server.dropped_messages
        reached = 0
        structlog.reset_defaults()
        with capture_logs() as logs:
            for _ in range(PAYLOADS):
                topic, data, received = _hostile(rng, rig)
                rig.hub.publish_raw(topic, data)
                reached += received
            rig.step()
        assert reached > 1000
        assert [e for e in logs if e["event"] == "callback_failed"] == []  # nothing escaped
        dropped = server_bus.dropped + rig.server.dropped_messages - before
        assert dropped == reached  # every payload a server handler saw was refused
        assert server_bus.callback_failures == 0
        assert {v["serial"] for v in rig.server.robot_list()} == {"r1"}
        job, _ = rig.server.submit_job(pickup="post", delivery="C1-T12")
        rig.server.dispatch()
        assert rig.run(lambda: rig.store.get(job.id).state is JobState.DELIVERED, 400.0)
    finally:
        rig.close()
