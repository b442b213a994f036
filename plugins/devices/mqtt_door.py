"""An automatic door controller on the network (MQTT), simulated for tests and the demo.

Topics (the robot side is :class:`executive.fleet.vdarobot.KinematicVdaRobot`):

* ``ariadne/v1/devices/door/<number>/command`` — ``{"command": "open", "code": "...",
  "robot": "r1"}``, sent by a robot with the code from its order's ``openDoor`` action;
* ``ariadne/v1/devices/door/<number>/state`` — ``{"door": n, "state": "open" | "closed" |
  "refused", "robot": ...}``, published by the controller.

The door opens on the right code (compared as :class:`~executive.datatypes.Secret`, never
logged or echoed), stays open ``hold_open_s`` after the last request and reports
``closed``; a wrong or missing code is ``refused``. Time runs on a ``threading.Timer``
(this is a device on the wall clock, not a simulation component).
"""

from __future__ import annotations

import threading
from typing import Any, ClassVar

import structlog

from executive.datatypes import Secret
from executive.fleet.bus import MessageBus
from executive.fleet.vdarobot import device_topic
from executive.hookspecs import hookimpl
from executive.interfaces import Device
from executive.spatialdb import Building

log = structlog.get_logger()


class MqttDoorDevice(Device):
    """A code-operated automatic door answering on the bus."""

    name: ClassVar[str] = "mqtt_door"
    kind: ClassVar[str] = "door"

    def __init__(self, *, bus: MessageBus, number: int, code: Secret | None,
                 hold_open_s: float = 10.0) -> None:
        self.bus = bus
        self.number = number
        self._code = code
        self.hold_open_s = hold_open_s
        self.state = "closed"
        self.openings = 0
        self.rejected = 0
        self._timer: threading.Timer | None = None
        self._lock = threading.Lock()

    @classmethod
    def for_building(cls, building: Building, bus: MessageBus, **kwargs: Any
                     ) -> list[MqttDoorDevice]:
        """One controller per numbered automatic door of ``building`` with its code."""
        out: dict[int, MqttDoorDevice] = {}
        for corridor in building.corridors:
            for _, element in corridor.doors():
                number = element.door_number
                if number is None or number in out or not element.is_automatic_door:
                    continue
                out[number] = cls(bus=bus, number=number, code=corridor.code("door", number),
                                  **kwargs)
        return list(out.values())

    def start(self) -> None:
        """Listen for commands and report ``closed``."""
        self.bus.subscribe(device_topic("door", self.number, "command"), self._on_command)
        self._report(None)

    def _report(self, robot: str | None) -> None:
        self.bus.publish(device_topic("door", self.number, "state"),
                         {"door": self.number, "state": self.state, "robot": robot})

    def _on_command(self, topic: str, payload: dict[str, Any]) -> None:
        robot = payload.get("robot") if isinstance(payload.get("robot"), str) else None
        if payload.get("command") != "open":
            log.warning("message_dropped", layer="fleet", topic=topic, reason="unknown command")
            return
        given = payload.get("code")
        code = Secret(given) if isinstance(given, str) else None
        with self._lock:
            if self._code is not None and code != self._code:
                self.rejected += 1
                log.info("door_request_refused", layer="fleet", door=self.number, robot=robot,
                         why="wrong_code")
                state = self.state
                self.state = "refused"
                self._report(robot)
                self.state = state
                return
            if self.state != "open":
                self.openings += 1
                log.info("door_opened", layer="fleet", door=self.number, robot=robot)
            self.state = "open"
            if self._timer is not None:
                self._timer.cancel()
            self._timer = threading.Timer(self.hold_open_s, self._close)
            self._timer.daemon = True
            self._timer.start()
        self._report(robot)

    def _close(self) -> None:
        with self._lock:
            self.state = "closed"
        self._report(None)

    def stop(self) -> None:
        """Cancel the closing timer."""
        if self._timer is not None:
            self._timer.cancel()


@hookimpl
def register_devices() -> list[type[Device]]:
    """The MQTT door controller."""
    return [MqttDoorDevice]
