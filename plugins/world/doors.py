"""The simulated automatic door (fire doors, sliding doors): opens on the right code.

A :class:`SimulatedAutomaticDoor` is ``closed`` until a request with the right code
(:class:`~executive.datatypes.Secret`) arrives; it then takes ``opening_s`` to open, stays
``open`` for ``hold_open_s`` after the last request or :meth:`~SimulatedAutomaticDoor.hold`
(a robot standing in the light barrier), and takes ``closing_s`` to close. A jammed door
(fault) refuses every request until it is freed. Codes are compared, never logged.
"""

from __future__ import annotations

import math
from typing import ClassVar

import structlog

from executive.datatypes import Secret
from executive.hookspecs import hookimpl
from executive.interfaces import Device

log = structlog.get_logger()

DOOR_STATES = ("closed", "opening", "open", "closing", "jammed")


class SimulatedAutomaticDoor(Device):
    """A simulated automatic door: code-operated, closes after a timeout, can jam."""

    name: ClassVar[str] = "sim_door"
    kind: ClassVar[str] = "door"

    def __init__(
        self,
        *,
        number: int,
        code: Secret | None,
        opening_s: float = 2.0,
        hold_open_s: float = 10.0,
        closing_s: float = 2.0,
    ) -> None:
        self.number = number
        self._code = code
        self.opening_s = opening_s
        self.hold_open_s = hold_open_s
        self.closing_s = closing_s
        self.state = "closed"
        self._since_s = 0.0
        self._close_at_s = 0.0
        self._jammed_until_s: float | None = None
        self.openings = 0
        self.rejected = 0

    # ----------------------------------------------------------------- requests

    def request_open(self, code: Secret | None, now_s: float, *, robot: str | None = None) -> bool:
        """Ask the door to open; ``True`` if the code is right and the door is not jammed."""
        if self.state == "jammed":
            log.info("door_request_refused", layer="simulation", door=self.number, robot=robot,
                     why="jammed")
            return False
        if self._code is not None and code != self._code:
            self.rejected += 1
            log.info("door_request_refused", layer="simulation", door=self.number, robot=robot,
                     why="wrong_code")
            return False
        if self.state in ("closed", "closing"):
            self._set("opening", now_s, robot=robot)
            self.openings += 1
        self._close_at_s = max(self._close_at_s, now_s + self.opening_s + self.hold_open_s)
        return True

    def hold(self, now_s: float) -> None:
        """Keep an open (or opening) door open: something stands in the light barrier."""
        if self.state in ("open", "opening"):
            self._close_at_s = max(self._close_at_s, now_s + self.hold_open_s)

    @property
    def is_open(self) -> bool:
        """The leaf is fully open (a robot may pass)."""
        return self.state == "open"

    def bus_state(self) -> str:
        """``open``, ``closed`` or ``jammed`` as the device bus reports it."""
        if self.state == "jammed":
            return "jammed"
        return "open" if self.state == "open" else "closed"

    # ----------------------------------------------------------------- faults

    def jam(self, now_s: float, *, until_s: float = math.inf) -> None:
        """Jam the door shut until ``until_s`` (a fault)."""
        self._jammed_until_s = until_s
        self._set("jammed", now_s)

    def free(self, now_s: float) -> None:
        """End a jam: the door is closed and works again."""
        self._jammed_until_s = None
        if self.state == "jammed":
            self._set("closed", now_s)

    # ----------------------------------------------------------------- time

    def step(self, now_s: float, dt_s: float) -> None:
        """Advance the door's state machine to ``now_s``."""
        if self.state == "jammed":
            if self._jammed_until_s is not None and now_s >= self._jammed_until_s:
                self.free(now_s)
            return
        if self.state == "opening" and now_s - self._since_s >= self.opening_s:
            self._set("open", now_s)
        elif self.state == "open" and now_s >= self._close_at_s:
            self._set("closing", now_s)
        elif self.state == "closing" and now_s - self._since_s >= self.closing_s:
            self._set("closed", now_s)

    def _set(self, state: str, now_s: float, *, robot: str | None = None) -> None:
        log.info("door_changed", layer="simulation", door=self.number, source=self.state,
                 dest=state, robot=robot)
        self.state = state
        self._since_s = now_s


@hookimpl
def register_devices() -> list[type[Device]]:
    """The simulated automatic door."""
    return [SimulatedAutomaticDoor]
