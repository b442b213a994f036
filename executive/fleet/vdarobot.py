"""A kinematic VDA 5050 robot: follows an order's nodes, runs its actions, reports state.

Not the executive (that drives a simulated or real robot through the five layers): this is
the protocol side of a robot reduced to kinematics, for the server's embedded fleet, the
fleet tests and the load benchmark. It drives from node to node at ``speed_mps`` (an edge
between two maps is an elevator ride of ``ride_s``), and at each node runs its actions in
order:

* ``openDoor`` / ``callElevator`` / ``selectFloor`` — commands the door or elevator device
  over the bus with the code from the order (:mod:`plugins.devices.mqtt_door` topics) and
  waits for the device to report ``open`` / ``arrived``; refused or silent for
  ``device_timeout_s``: the action FAILED, the robot stops and reports an error;
* ``pick`` / ``drop`` / ``startCharging`` — take ``service_s``;
* everything else (drive modes, ``stopAtDoor``, ``dock``) finishes at once.

``instantActions``: ``cancelOrder`` drops the order, ``startPause`` / ``stopPause`` pause.
Time comes from :meth:`step` (``now_s`` of any clock): the robot never sleeps.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import Any

import structlog

from executive.fleet import vda5050
from executive.fleet.bus import MessageBus

log = structlog.get_logger()

DEVICE_PREFIX = "ariadne/v1/devices"


def device_topic(kind: str, number: int, leaf: str) -> str:
    """``ariadne/v1/devices/<kind>/<number>/<leaf>`` (leaf: ``command`` or ``state``)."""
    return f"{DEVICE_PREFIX}/{kind}/{number}/{leaf}"


class KinematicVdaRobot:
    """See the module docstring."""

    def __init__(
        self,
        *,
        serial: str,
        bus: MessageBus,
        manufacturer: str = vda5050.DEFAULT_MANUFACTURER,
        start: tuple[float, float, int] = (0.0, 0.0, 0),
        speed_mps: float = 1.0,
        ride_s: float = 2.0,
        service_s: float = 1.0,
        device_timeout_s: float = 10.0,
        battery: float = 100.0,
        drain_per_m: float = 0.01,
    ) -> None:
        self.serial = serial
        self.bus = bus
        self.header = vda5050.HeaderFactory(manufacturer=manufacturer, serial=serial)
        self.x_m, self.y_m, self.floor = float(start[0]), float(start[1]), int(start[2])
        self.yaw_rad = 0.0
        self.speed_mps = speed_mps
        self.ride_s = ride_s
        self.service_s = service_s
        self.device_timeout_s = device_timeout_s
        self.battery = battery
        self.drain_per_m = drain_per_m
        self.order: vda5050.Order | None = None
        self.paused = False
        self.errors: list[dict[str, Any]] = []
        self._lock = threading.RLock()
        self._node = 0  # index of the node we drive to / are at
        self._action = 0  # index of the next action at that node
        self._action_states: dict[str, tuple[str, str]] = {}
        self._busy_until_s: float | None = None
        self._waiting: tuple[str, int, str] | None = None  # (kind, number, wanted state)
        #: The last state each device reported since the robot commanded it, by its topic.
        self._device_replies: dict[str, str] = {}
        self._ride_left_s = 0.0
        self._last_node = ("", 0)
        self._speed_now = 0.0
        self._now_s = 0.0
        self._device_subs: set[str] = set()

    # ----------------------------------------------------------------- bus

    def topic(self, name: str) -> str:
        """This robot's VDA 5050 topic ``name``."""
        return self.header.topic(name)

    def connect(self) -> None:
        """Set the last will, connect, subscribe, announce ONLINE."""
        broken = vda5050.build_connection(self.header, "CONNECTIONBROKEN")
        self.bus.set_will(self.topic("connection"), broken, retain=True)
        self.bus.connect()
        self.bus.subscribe(self.topic("order"), self._on_order)
        self.bus.subscribe(self.topic("instantActions"), self._on_instant)
        self.bus.publish(self.topic("connection"),
                         vda5050.build_connection(self.header, "ONLINE"), retain=True)

    def disconnect(self) -> None:
        """Announce OFFLINE and close the bus cleanly."""
        self.bus.publish(self.topic("connection"),
                         vda5050.build_connection(self.header, "OFFLINE"), retain=True)
        self.bus.close()

    def _on_order(self, topic: str, payload: dict[str, Any]) -> None:
        try:
            order = vda5050.parse_order(payload)
        except vda5050.MessageError as error:
            log.warning("message_dropped", layer="fleet", topic=topic, reason=str(error))
            return
        with self._lock:
            self.order = order
            self._node, self._action = 0, 0
            self._action_states = {a.action_id: (a.action_type, "WAITING")
                                   for n in order.nodes for a in n.actions}
            self._busy_until_s = None
            self._waiting = None
            self.errors = []
        log.info("order_received", layer="fleet", robot=self.serial, order=order.order_id,
                 nodes=len(order.nodes))

    def _on_instant(self, topic: str, payload: dict[str, Any]) -> None:
        try:
            actions = vda5050.parse_instant_actions(payload)
        except vda5050.MessageError as error:
            log.warning("message_dropped", layer="fleet", topic=topic, reason=str(error))
            return
        with self._lock:
            for action_type, _ in actions:
                if action_type == "cancelOrder" and self.order is not None:
                    for aid, (kind, status) in self._action_states.items():
                        if status not in ("FINISHED", "FAILED"):
                            self._action_states[aid] = (kind, "FAILED")
                    self._node = len(self.order.nodes)
                elif action_type == "startPause":
                    self.paused = True
                elif action_type == "stopPause":
                    self.paused = False

    def _on_device(self, topic: str, payload: dict[str, Any]) -> None:
        state = payload.get("state")
        if isinstance(state, str):
            with self._lock:
                # by topic: a door closing behind the robot must not hide the car's arrival
                self._device_replies[topic] = state

    # ----------------------------------------------------------------- motion

    @property
    def done(self) -> bool:
        """No order, or every node of it reached and every action run."""
        return self.order is None or self._node >= len(self.order.nodes)

    def step(self, now_s: float, dt_s: float) -> None:
        """Advance the robot by ``dt_s`` to ``now_s``."""
        with self._lock:
            self._now_s = now_s
            self._speed_now = 0.0
            if self.order is None or self.done or self.paused or self._fatal():
                return
            node = self.order.nodes[self._node]
            if self._ride_left_s > 0:
                self._ride_left_s -= dt_s
                if self._ride_left_s <= 0:
                    self.x_m, self.y_m = node.x_m, node.y_m
                    self.floor = node.floor if node.floor is not None else self.floor
                return
            if (node.floor is not None and node.floor != self.floor):
                self._ride_left_s = self.ride_s
                return
            dx, dy = node.x_m - self.x_m, node.y_m - self.y_m
            dist = math.hypot(dx, dy)
            reach = self.speed_mps * dt_s
            if dist > 1e-6:
                self.yaw_rad = math.atan2(dy, dx)
                move = min(dist, reach)
                self.x_m += dx / dist * move
                self.y_m += dy / dist * move
                self.battery = max(0.0, self.battery - move * self.drain_per_m)
                self._speed_now = move / dt_s if dt_s > 0 else 0.0
                if move < dist:
                    return
            self._last_node = (node.node_id, node.sequence_id)
            self._run_actions(node, now_s)

    def _fatal(self) -> bool:
        return any(e["errorLevel"] == "FATAL" for e in self.errors)

    def _run_actions(self, node: vda5050.OrderNode, now_s: float) -> None:
        while self._action < len(node.actions):
            action = node.actions[self._action]
            status = self._action_states[action.action_id][1]
            if status == "WAITING":
                self._begin(action, now_s)
            if not self._finished(action, now_s):
                return
            self._action += 1
        self._node += 1
        self._action = 0

    def _set(self, action: vda5050.OrderAction, status: str) -> None:
        self._action_states[action.action_id] = (action.action_type, status)

    def _begin(self, action: vda5050.OrderAction, now_s: float) -> None:
        self._set(action, "RUNNING")
        kind = action.action_type
        if kind in ("pick", "drop", "startCharging"):
            self._busy_until_s = now_s + self.service_s
        elif kind in vda5050.CODED_ACTIONS:
            params = action.parameters
            device, number, wanted, command = (
                ("door", params.get("door"), "open", "open") if kind == "openDoor" else
                ("elevator", params.get("elevator"), "arrived",
                 "call" if kind == "callElevator" else "select"))
            if number is None:  # a manual door or an unnumbered device: nothing to command
                self._busy_until_s = now_s
                return
            state_topic = device_topic(device, int(number), "state")
            self._device_replies.pop(state_topic, None)
            self._waiting = (device, int(number), wanted)
            if state_topic not in self._device_subs:
                self._device_subs.add(state_topic)
                self.bus.subscribe(state_topic, self._on_device)
            command_payload: dict[str, Any] = {"command": command, "robot": self.serial}
            for key in ("floor", "to_floor", "stop"):
                if key in params:
                    command_payload[key] = params[key]
            if action.code is not None:
                command_payload["code"] = action.code.reveal()
            self.bus.publish(device_topic(device, int(number), "command"), command_payload)
            self._busy_until_s = now_s + self.device_timeout_s
        else:
            self._busy_until_s = now_s

    def _finished(self, action: vda5050.OrderAction, now_s: float) -> bool:
        status = self._action_states[action.action_id][1]
        if status in ("FINISHED", "FAILED"):
            return status == "FINISHED"
        if self._waiting is not None:
            reply = self._device_replies.get(device_topic(*self._waiting[:2], "state"))
            if reply == self._waiting[2]:
                self._waiting = None
                self._set(action, "FINISHED")
                return True
            if reply == "refused" or (self._busy_until_s is not None
                                      and now_s >= self._busy_until_s):
                device, number, _ = self._waiting
                self._waiting = None
                self._set(action, "FAILED")
                self.errors.append({"errorType": f"{device}Failed", "errorLevel": "FATAL",
                                    "errorDescription": f"{device} {number} did not answer",
                                    "errorReferences": [{"referenceKey": "actionId",
                                                         "referenceValue": action.action_id}]})
                return False
            return False
        if self._busy_until_s is not None and now_s < self._busy_until_s:
            return False
        self._set(action, "FINISHED")
        return True

    # ----------------------------------------------------------------- reports

    def report(self) -> vda5050.RobotStateReport:
        """The state to publish now."""
        with self._lock:
            order = self.order
            left = order.nodes[self._node:] if order is not None else ()
            return vda5050.RobotStateReport(
                order_id=order.order_id if order else "",
                order_update_id=order.order_update_id if order else 0,
                last_node_id=self._last_node[0], last_node_sequence_id=self._last_node[1],
                driving=self._speed_now > 0, paused=self.paused, x_m=self.x_m, y_m=self.y_m,
                yaw_rad=self.yaw_rad, floor=self.floor, battery_charge=self.battery,
                charging=False,
                node_states=vda5050.node_states(left),
                action_states=vda5050.action_states(self._action_states),
                errors=list(self.errors), velocity_mps=self._speed_now)

    def publish_state(self) -> dict[str, Any]:
        """Publish (and return) a ``state`` message."""
        message = vda5050.build_state(self.header, self.report())
        self.bus.publish(self.topic("state"), message)
        return message


def run_robots(robots: list[KinematicVdaRobot], *, clock: Callable[[], float],
               stop: threading.Event, rate_hz: float = 2.0, dt_s: float = 0.1) -> None:
    """Step ``robots`` every ``dt_s`` of ``clock`` and publish states at ``rate_hz`` until
    ``stop`` is set (a thread body for the embedded fleet and the tests)."""
    next_report = clock()
    last = clock()
    while not stop.is_set():
        now = clock()
        for robot in robots:
            robot.step(now, now - last)
        last = now
        if now >= next_report:
            for robot in robots:
                robot.publish_state()
            next_report = now + 1.0 / rate_hz
        stop.wait(dt_s)
