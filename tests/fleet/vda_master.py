"""A minimal master control written from the VDA 5050 2.1 document alone.

It imports nothing of Ariadne (only paho-mqtt and the standard library), so the end-to-end
test that drives ``ariadne robot --sim`` with it checks the robot against the standard,
not against Ariadne's own client: topics ``uagv/v2/<manufacturer>/<serial>/<topic>``
(6.3), the protocol header (6.4), orders of nodes and edges with base and horizon (6.6),
instant actions (6.9), and the robot's state, connection and factsheet (6.10, 6.14, 6.15).
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from datetime import UTC, datetime
from typing import Any

import paho.mqtt.client as mqtt


class Master:
    """One master control talking to one vehicle through a broker."""

    def __init__(self, host: str, port: int, manufacturer: str, serial: str) -> None:
        self.manufacturer, self.serial = manufacturer, serial
        self.base = f"uagv/v2/{manufacturer}/{serial}"
        self._header_ids: dict[str, int] = {}
        self._lock = threading.Lock()
        self.states: list[dict[str, Any]] = []
        self.factsheets: list[dict[str, Any]] = []
        self.connections: list[str] = []
        self._client = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2,
                                   client_id=f"thirdparty-master-{serial}")
        self._client.on_message = self._on_message
        self._client.connect(host, port)
        for leaf in ("state", "factsheet", "connection"):
            self._client.subscribe(f"{self.base}/{leaf}", qos=1)
        self._client.loop_start()

    def close(self) -> None:
        """Disconnect."""
        self._client.loop_stop()
        self._client.disconnect()

    def _on_message(self, client: Any, userdata: Any, message: Any) -> None:
        payload = json.loads(message.payload)
        leaf = message.topic.rsplit("/", 1)[1]
        with self._lock:
            if leaf == "state":
                self.states.append(payload)
            elif leaf == "factsheet":
                self.factsheets.append(payload)
            else:
                self.connections.append(payload["connectionState"])

    # ----------------------------------------------------------------- sending

    def header(self, topic: str) -> dict[str, Any]:
        """The protocol header (6.4): headerId per topic from 0, an ISO 8601 UTC time."""
        n = self._header_ids.get(topic, 0)
        self._header_ids[topic] = n + 1
        now = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"
        return {"headerId": n, "timestamp": now, "version": "2.1.0",
                "manufacturer": self.manufacturer, "serialNumber": self.serial}

    def order(self, order_id: str, update_id: int,
              nodes: list[tuple[str, int, float, float, bool]],
              edges: list[tuple[str, int, bool]]) -> None:
        """Send an order: ``nodes`` (nodeId, sequenceId, x, y, released) on map ``level0``,
        ``edges`` (edgeId, sequenceId, released) between consecutive nodes."""
        message = {
            **self.header("order"), "orderId": order_id, "orderUpdateId": update_id,
            "nodes": [{"nodeId": n, "sequenceId": s, "released": r, "actions": [],
                       "nodePosition": {"x": x, "y": y, "mapId": "level0",
                                        "allowedDeviationXY": 1.5}}
                      for n, s, x, y, r in nodes],
            "edges": [{"edgeId": e, "sequenceId": s, "released": r, "actions": [],
                       "startNodeId": nodes[i][0], "endNodeId": nodes[i + 1][0]}
                      for i, (e, s, r) in enumerate(edges)],
        }
        self._client.publish(f"{self.base}/order", json.dumps(message), qos=1)

    def instant(self, *actions: tuple[str, str]) -> None:
        """Send instant actions (actionType, actionId) without parameters."""
        message = {**self.header("instantActions"),
                   "actions": [{"actionType": t, "actionId": i, "blockingType": "NONE"}
                               for t, i in actions]}
        self._client.publish(f"{self.base}/instantActions", json.dumps(message), qos=1)

    # ----------------------------------------------------------------- reading

    def last_state(self) -> dict[str, Any] | None:
        """The newest state message."""
        with self._lock:
            return self.states[-1] if self.states else None

    def wait(self, predicate: Callable[[dict[str, Any]], bool], timeout_s: float
             ) -> dict[str, Any] | None:
        """The first new state that satisfies ``predicate`` within ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            state = self.last_state()
            if state is not None and predicate(state):
                return state
            time.sleep(0.1)
        return None
