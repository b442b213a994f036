"""A simulated RoboteQ motor controller on a serial line, with the base it drives.

:class:`RoboteqEmulator` runs in a thread on the master side of a pseudo-terminal pair; the
driver (:class:`plugins.drives.roboteq.RoboteqDrive`) opens the slave device,
:attr:`RoboteqEmulator.device`, through real pyserial. It echoes every CR-terminated line
and answers the commands the driver uses (``?FID``, ``^RWD``, ``!MG``, ``!EX``, ``!S``,
``!G``, ``?C``, ``?CR``, ``?V``, ``?DI``, ``?FF``; ``-`` for anything else). Commanded RPM
is integrated into the two encoder counters (``counts_per_rev`` per motor revolution) on
every pass of its loop; with ``wheel_base_m`` and ``wheel_radius_m`` it also moves the true
pose of the base it drives (channel 1 left, channel 2 right, exact arcs), which a test can
hand to a scanner emulator. The serial watchdog (``^RWD``) stops the motors when commands
stop coming, as on the real controller.

Faults for tests: :meth:`RoboteqEmulator.silence` (no echo, no answer: a dead controller
on a live line), :meth:`RoboteqEmulator.garble` (the next answers are garbage, random or
given), :meth:`RoboteqEmulator.stop` (the line goes away).

Without hardware: ``python -m plugins.drives.roboteq_emulator`` prints the device to give
the driver (``port=``) and runs until interrupted.
"""

from __future__ import annotations

import argparse
import math
import threading
import time
from collections import deque
from collections.abc import Sequence

import numpy as np
import structlog

from executive.datatypes import Pose
from executive.emulator_line import EmulatorLine, LineEmulator
from executive.logs import configure_logging
from plugins.drives.roboteq import CR, arc_delta

log = structlog.get_logger()

FIRMWARE = b"FID=Roboteq v2.1 emulator"
#: Fault flag of an emergency stop in ``?FF``.
FF_EMERGENCY_STOP = 0x10
_INT32 = 1 << 32


def _wrap32(value: float) -> int:
    return (int(round(value)) + (_INT32 >> 1)) % _INT32 - (_INT32 >> 1)


class RoboteqEmulator(LineEmulator):
    """A two-channel RoboteQ controller on a pty (``port=None``) or a pyserial port/URL.

    ``counts_per_rev``: encoder counts per motor revolution; ``max_rpm``: the RPM of a
    ``!G`` power of 1000; ``battery_v``: the volts ``?V`` reports; ``echo``: echo each
    line. ``wheel_base_m`` / ``wheel_radius_m`` / ``gear_ratio`` / ``pose``: the base
    whose true pose is integrated (none without them). ``inputs``: digital inputs by number.
    """

    thread_name = "roboteq-emulator"

    def __init__(
        self,
        port: str | None = None,
        *,
        counts_per_rev: int = 4096,
        max_rpm: float = 3000.0,
        battery_v: float = 25.0,
        echo: bool = True,
        wheel_base_m: float | None = None,
        wheel_radius_m: float | None = None,
        gear_ratio: float = 1.0,
        pose: Pose | None = None,
        seed: int = 0,
    ) -> None:
        self.counts_per_rev = float(counts_per_rev)
        self.max_rpm = float(max_rpm)
        self.battery_v = float(battery_v)
        self.echo = echo
        self.wheel_base_m = wheel_base_m
        self.wheel_radius_m = wheel_radius_m
        self.gear_ratio = float(gear_ratio)
        self.inputs: dict[int, bool] = {}
        # observable state for tests
        self.commands: list[str] = []
        self.watchdog_trips = 0
        self.estopped = False
        self.watchdog_s = 0.0
        self._lock = threading.Lock()
        self._rpm = [0.0, 0.0]
        self._counts = [0.0, 0.0]
        self._relative = [0.0, 0.0]
        self._pose = pose or Pose()
        self._rng = np.random.default_rng(seed)
        self._silent = False
        self._garble: deque[bytes | None] = deque()
        self._rx = b""
        self._last_command = time.monotonic()
        self._last_tick = time.monotonic()
        self._init_thread()
        self._line = EmulatorLine(port, baud=115200)
        self.device = self._line.device

    # ----------------------------------------------------------------- observation

    @property
    def counts(self) -> tuple[int, int]:
        """The encoder counters of channels 1 and 2 (signed 32 bit)."""
        with self._lock:
            return _wrap32(self._counts[0]), _wrap32(self._counts[1])

    @property
    def rpm(self) -> tuple[float, float]:
        """The motor RPM of channels 1 and 2 now (0 while stopped)."""
        with self._lock:
            return self._rpm[0], self._rpm[1]

    @property
    def pose(self) -> Pose:
        """The base's true pose (its start pose without wheel geometry)."""
        with self._lock:
            return self._pose

    # ----------------------------------------------------------------- control

    def silence(self) -> None:
        """Go silent: no echo, no answers (the line stays open; the motors keep the watchdog)."""
        self._silent = True

    def resume(self) -> None:
        """Undo :meth:`silence`."""
        self._silent = False

    def garble(self, count: int = 1, *, answer: bytes | None = None) -> None:
        """Answer the next ``count`` lines with ``answer`` (default random bytes) + CR."""
        self._garble.extend([answer] * count)

    def set_input(self, number: int, value: bool) -> None:
        """Set digital input ``number`` (the payload switch, say)."""
        self.inputs[number] = bool(value)

    def _on_start(self) -> None:
        """The controller's clocks start with the thread."""
        self._last_tick = self._last_command = time.monotonic()

    # ----------------------------------------------------------------- the line

    def _write(self, data: bytes) -> None:
        self._line.write(data)

    # ----------------------------------------------------------------- the loop

    def _run(self) -> None:
        bound = log.bind(layer="drive", emulator="roboteq", device=self.device)
        bound.info("roboteq_emulator_started")
        try:
            while not self._stop.is_set():
                data = self._read(0.005)
                self._tick()
                if data and not self._silent:
                    self._on_bytes(data)
        except OSError as exc:  # the line was closed under us
            if not self._stop.is_set():
                bound.warning("roboteq_emulator_line_failed", reason=str(exc))
        bound.info("roboteq_emulator_stopped", commands=len(self.commands))

    def _tick(self) -> None:
        """Integrate the motors since the last tick; trip the watchdog when due."""
        now = time.monotonic()
        with self._lock:
            dt = now - self._last_tick
            self._last_tick = now
            if self.watchdog_s > 0 and now - self._last_command > self.watchdog_s and any(
                    self._rpm):
                self._rpm = [0.0, 0.0]
                self.watchdog_trips += 1
            if dt <= 0 or not any(self._rpm):
                return
            revs = [rpm / 60.0 * dt for rpm in self._rpm]
            for i in (0, 1):
                self._counts[i] += revs[i] * self.counts_per_rev
                self._relative[i] += revs[i] * self.counts_per_rev
            if self.wheel_base_m is not None and self.wheel_radius_m is not None:
                metres = [r / self.gear_ratio * 2.0 * math.pi * self.wheel_radius_m for r in revs]
                self._pose = self._pose.compose(arc_delta(metres[0], metres[1],
                                                          self.wheel_base_m))

    def _on_bytes(self, data: bytes) -> None:
        self._rx += data
        while True:
            end = self._rx.find(CR)
            if end < 0:
                self._rx = self._rx[-256:]
                return
            line, self._rx = self._rx[:end].strip(b"\n "), self._rx[end + 1:]
            if not line:
                continue
            text = line.decode("latin-1")
            self.commands.append(text)
            answer = self._answer(text)
            if self._garble:
                junk = self._garble.popleft()
                if junk is None:
                    junk = self._rng.integers(33, 127, int(self._rng.integers(3, 20)),
                                              dtype=np.uint8).tobytes()
                answer = junk
            self._write((line + CR if self.echo else b"") + answer + CR)

    def _answer(self, text: str) -> bytes:
        parts = text.split()
        head, args = parts[0].upper(), parts[1:]
        try:
            numbers = [int(a) for a in args]
        except ValueError:
            return b"-"
        if head.startswith(("!", "^")):
            with self._lock:
                self._last_command = time.monotonic()
        if head == "?FID":
            return FIRMWARE
        if head == "^RWD" and len(numbers) == 1 and numbers[0] >= 0:
            self.watchdog_s = numbers[0] / 1000.0
            return b"+"
        if head == "!EX" and not numbers:
            with self._lock:
                self.estopped, self._rpm = True, [0.0, 0.0]
            return b"+"
        if head == "!MG" and not numbers:
            self.estopped = False
            return b"+"
        if head in ("!S", "!G") and len(numbers) == 2 and numbers[0] in (1, 2):
            rpm = numbers[1] if head == "!S" else numbers[1] / 1000.0 * self.max_rpm
            if not self.estopped:
                with self._lock:
                    self._rpm[numbers[0] - 1] = max(-self.max_rpm, min(self.max_rpm, rpm))
            return b"+"
        return self._query(head, numbers)

    def _query(self, head: str, numbers: list[int]) -> bytes:
        with self._lock:
            if head == "?C":
                values = [_wrap32(c) for c in self._counts]
            elif head == "?CR":
                values = [_wrap32(c) for c in self._relative]
                self._relative = [c - v for c, v in zip(self._relative, values, strict=True)]
            elif head == "?V":
                values = [120, int(round(self.battery_v * 10)), 5000]
            elif head == "?FF":
                values = [FF_EMERGENCY_STOP if self.estopped else 0]
            elif head == "?DI" and len(numbers) == 1:
                return f"DI={int(self.inputs.get(numbers[0], False))}".encode()
            else:
                return b"-"
        if numbers and len(numbers) == 1 and 1 <= numbers[0] <= len(values):
            values = [values[numbers[0] - 1]]
        return (head[1:] + "=" + ":".join(str(v) for v in values)).encode("ascii")


def main(argv: Sequence[str] | None = None) -> int:
    """Run an emulator on a new pty until interrupted; print the device for the driver."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts-per-rev", type=int, default=4096)
    parser.add_argument("--battery-v", type=float, default=25.0)
    args = parser.parse_args(argv)
    configure_logging(level="warning")  # stdout carries only the device name
    return RoboteqEmulator(counts_per_rev=args.counts_per_rev, battery_v=args.battery_v).serve()


if __name__ == "__main__":
    raise SystemExit(main())
