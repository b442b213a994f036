"""A differential-drive base on a RoboteQ-style serial motor controller: the ``roboteq`` drive.

The controller speaks RoboteQ's ASCII command set over a serial line (pyserial, so a device
or any ``serial_for_url`` URL, e.g. a pty in the tests). Every line the host sends ends with
CR; the controller echoes it (unless echo is off) and answers with one CR-terminated line:
``+`` (accepted) or ``-`` (refused) for a command, ``KEY=v1:v2...`` for a query. The subset
used here:

==================  ======================================================================
``?FID``            firmware identification (``FID=...``): is a controller there?
``^RWD ms``         serial watchdog: the controller stops the motors ``ms`` after the last
                    command (the safe state when the host or the line dies)
``!MG``             release the emergency stop
``!EX``             emergency stop (motors off until ``!MG``)
``!S cc rpm``       closed-loop speed of channel ``cc`` (motor RPM)
``?C``              absolute encoder counts of both channels (``C=c1:c2``, signed 32 bit)
``?V``              volts (``V=internal:battery:5V``, tenths of a volt for the first two)
``?DI n``           digital input ``n`` (``DI=0|1``): the payload switch, if wired
==================  ======================================================================

:class:`RoboteqDrive` converts a :class:`~executive.datatypes.MotionCommand` (v, omega) to the
two wheels' motor RPM and integrates the encoder deltas of ``?C`` into a pose delta
(:meth:`RoboteqDrive.odometry`). A bad answer raises
:class:`~executive.errors.TelegramError` naming the command and the byte offset; a silent
controller raises :class:`~executive.errors.SensorError` after ``timeout_s`` (and
``retries``). Either way the drive goes to its safe state first: it sends ``!EX``
(best effort), ignores further commands and relies on the controller's serial watchdog
(``^RWD``, set at :meth:`RoboteqDrive.open`) to stop the motors even if ``!EX`` is lost.

The controller emulator for tests and bench work is :mod:`plugins.drives.roboteq_emulator`.
"""

from __future__ import annotations

import math
import re
import time
from typing import Any, ClassVar

import serial
import structlog

from executive.datatypes import MotionCommand, Pose
from executive.errors import ConfigError, SensorError, TelegramError
from executive.hookspecs import hookimpl
from executive.interfaces import Drive
from executive.localization.odometry import arc

log = structlog.get_logger()

CR = b"\r"
#: Longest answer line accepted; a longer run of bytes without CR is line noise.
MAX_LINE = 128
_INT = re.compile(rb"[-+]?[0-9]{1,11}")
_INT32 = 1 << 32


# --------------------------------------------------------------------------- protocol


def encode_line(text: str) -> bytes:
    """The bytes of one host line: ASCII ``text`` + CR (``ValueError`` for CR inside)."""
    if "\r" in text or "\n" in text:
        raise ValueError("a RoboteQ command line holds no CR or LF")
    return text.encode("ascii") + CR


def parse_ack(command: str, line: bytes) -> bool:
    """``True`` for ``+``, ``False`` for ``-``; anything else is a :class:`TelegramError`."""
    if line == b"+":
        return True
    if line == b"-":
        return False
    raise TelegramError(f"answer {_show(line)} to {command!r} is neither '+' nor '-'", offset=0)


def parse_values(query: str, line: bytes) -> tuple[int, ...]:
    """The integers of the answer ``KEY=v1:v2...`` to ``query`` (``?C``, ``?V``, ``?DI 3``).

    Raises :class:`TelegramError` whose offset is the first byte of ``line`` that does not
    fit: a wrong key, a missing ``=``, a field that is not a signed integer.
    """
    key = query.lstrip("?").split()[0].encode("ascii") + b"="
    if not line.startswith(key):
        at = next((i for i, (a, b) in enumerate(zip(line, key, strict=False)) if a != b),
                  min(len(line), len(key)))
        raise TelegramError(f"answer {_show(line)} to {query!r} does not start with "
                            f"{key.decode()!r}", offset=at)
    values: list[int] = []
    at = len(key)
    for field in line[len(key):].split(b":"):
        if _INT.fullmatch(field) is None:
            bad = next((i for i, c in enumerate(field)
                        if not (chr(c).isdigit() or (i == 0 and c in b"+-"))), len(field))
            raise TelegramError(f"answer {_show(line)} to {query!r}: field {_show(field)} is "
                                "not a signed integer", offset=at + bad)
        values.append(int(field))
        at += len(field) + 1
    return tuple(values)


def _show(data: bytes) -> str:
    text = data[:40].decode("latin-1")
    return repr(text + ("..." if len(data) > 40 else ""))


def counter_delta(new: int, old: int) -> int:
    """``new - old`` of a signed 32-bit encoder counter, across its wrap-around."""
    return (new - old + (_INT32 >> 1)) % _INT32 - (_INT32 >> 1)


# --------------------------------------------------------------------------- kinematics


def wheel_speeds_mps(command: MotionCommand, wheel_base_m: float) -> tuple[float, float]:
    """Left and right wheel speeds (m/s) of a differential drive for ``command``."""
    half = command.omega_radps * wheel_base_m / 2.0
    return command.v_mps - half, command.v_mps + half


def arc_delta(left_m: float, right_m: float, wheel_base_m: float) -> Pose:
    """The pose change (in the frame of the start pose) for the wheels' distances.

    Exact for a constant-curvature arc, which is what two constant wheel speeds drive.
    """
    return arc(Pose(), (left_m + right_m) / 2.0, (right_m - left_m) / wheel_base_m)


# --------------------------------------------------------------------------- the drive


class RoboteqDrive(Drive):
    """Differential-drive base on a RoboteQ serial motor controller (two channels).

    Geometry: ``wheel_base_m`` (between the wheels' contact points), ``wheel_radius_m``,
    ``counts_per_rev`` (encoder counts per *motor* revolution, quadrature included) and
    ``gear_ratio`` (motor revolutions per wheel revolution). ``left_channel`` /
    ``right_channel`` name the controller channels (1 or 2); ``invert_left`` /
    ``invert_right`` flip a mirrored motor. Commands are clamped to ``max_speed_mps``,
    ``max_omega_radps`` and (both wheels scaled alike, keeping the curvature)
    ``max_rpm``. ``watchdog_s`` is written to the controller (``^RWD``). Battery
    volts map linearly from ``battery_empty_v`` (0) to ``battery_full_v`` (1);
    ``payload_input`` is the digital input of a payload switch (``None``: none wired).
    ``port`` is a device or a pyserial URL.
    """

    name: ClassVar[str] = "roboteq"
    summary: ClassVar[str] = "differential-drive base on a RoboteQ serial motor controller"

    def __init__(
        self,
        *,
        port: str,
        wheel_base_m: float,
        wheel_radius_m: float,
        counts_per_rev: int,
        gear_ratio: float = 1.0,
        baud: int = 115200,
        max_rpm: float = 3000.0,
        max_speed_mps: float = 0.8,
        max_omega_radps: float = 1.2,
        left_channel: int = 1,
        right_channel: int = 2,
        invert_left: bool = False,
        invert_right: bool = False,
        timeout_s: float = 0.2,
        retries: int = 1,
        watchdog_s: float = 0.5,
        battery_empty_v: float = 22.0,
        battery_full_v: float = 27.0,
        payload_input: int | None = None,
    ) -> None:
        for key, value in (("wheel_base_m", wheel_base_m), ("wheel_radius_m", wheel_radius_m),
                           ("counts_per_rev", counts_per_rev), ("gear_ratio", gear_ratio),
                           ("max_rpm", max_rpm), ("max_speed_mps", max_speed_mps),
                           ("max_omega_radps", max_omega_radps), ("timeout_s", timeout_s),
                           ("watchdog_s", watchdog_s), ("baud", baud)):
            if not isinstance(value, int | float) or not value > 0:
                raise ConfigError(f"roboteq {key} must be a positive number, not {value!r}")
        if {left_channel, right_channel} != {1, 2}:
            raise ConfigError("roboteq left_channel and right_channel must be 1 and 2 "
                              f"(one each), not {left_channel} and {right_channel}")
        if not battery_full_v > battery_empty_v:
            raise ConfigError("roboteq battery_full_v must exceed battery_empty_v")
        if not isinstance(retries, int) or retries < 0:
            raise ConfigError(f"roboteq retries must be a count >= 0, not {retries!r}")
        if payload_input is not None and (not isinstance(payload_input, int)
                                          or payload_input < 1):
            raise ConfigError(f"roboteq payload_input must be an input number >= 1, "
                              f"not {payload_input!r}")
        self.port = port
        self.baud = int(baud)
        self.wheel_base_m = float(wheel_base_m)
        self.wheel_radius_m = float(wheel_radius_m)
        self.counts_per_rev = float(counts_per_rev)
        self.gear_ratio = float(gear_ratio)
        self.max_rpm = float(max_rpm)
        self.max_speed_mps = float(max_speed_mps)
        self.max_omega_radps = float(max_omega_radps)
        self.channels = (left_channel, right_channel)
        self.signs = (-1 if invert_left else 1, -1 if invert_right else 1)
        self.timeout_s = float(timeout_s)
        self.retries = retries
        self.watchdog_s = float(watchdog_s)
        self.battery_empty_v = float(battery_empty_v)
        self.battery_full_v = float(battery_full_v)
        self.payload_input = payload_input
        #: The command in force (clamped); zero after a stop or a fault.
        self.command = MotionCommand(0.0, 0.0)
        #: The error that put the drive into its safe state, if any.
        self.fault: SensorError | None = None
        self.stopped = False
        #: Distance driven by the wheels' centre point (m), from the encoders.
        self.distance_m = 0.0
        self.exchanges = 0
        self._serial: Any = None
        self._counts: tuple[int, int] | None = None

    # ----------------------------------------------------------------- geometry

    @property
    def metres_per_count(self) -> float:
        """Wheel travel of one encoder count."""
        return 2.0 * math.pi * self.wheel_radius_m / (self.counts_per_rev * self.gear_ratio)

    def rpm_of(self, command: MotionCommand) -> tuple[float, float]:
        """Left and right motor RPM for ``command`` (after clamping, see the class doc)."""
        left, right = wheel_speeds_mps(command, self.wheel_base_m)
        per_mps = 60.0 * self.gear_ratio / (2.0 * math.pi * self.wheel_radius_m)
        rpm = (left * per_mps, right * per_mps)
        peak = max(abs(rpm[0]), abs(rpm[1]))
        if peak > self.max_rpm:
            rpm = (rpm[0] * self.max_rpm / peak, rpm[1] * self.max_rpm / peak)
        return rpm

    @property
    def moving(self) -> bool:
        """The base is commanded to move."""
        return self.fault is None and not self.stopped and (
            self.command.v_mps != 0.0 or self.command.omega_radps != 0.0)

    # ----------------------------------------------------------------- lifecycle

    def open(self) -> None:
        """Open the port, check the controller, set its watchdog, release it, read counts."""
        if self._serial is not None:
            return
        try:
            self._serial = serial.serial_for_url(self.port, baudrate=self.baud, timeout=0.02)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise SensorError(f"cannot open roboteq port {self.port}: {exc}") from None
        self.fault = None
        self.stopped = False
        try:
            answer = self._exchange("?FID")
            if not answer.startswith(b"FID="):
                raise self._failed("?FID", TelegramError(
                    f"answer {_show(answer)} to '?FID' is not a firmware id", offset=0))
            self._command(f"^RWD {max(1, round(self.watchdog_s * 1000))}")
            self._command("!MG")
            for channel in (1, 2):
                self._command(f"!S {channel} 0")
            self._counts = self._read_counts()
        except BaseException:
            self._close_port()
            raise
        log.info("roboteq_opened", layer="drive", port=self.port, baud=self.baud,
                 firmware=answer[4:44].decode("latin-1"))

    def close(self) -> None:
        """Command zero speed (best effort) and close the port (idempotent)."""
        if self._serial is None:
            return
        if self.fault is None:
            try:
                for channel in (1, 2):
                    self._command(f"!S {channel} 0")
            except SensorError as exc:
                log.warning("roboteq_stop_failed", layer="drive", port=self.port,
                            reason=str(exc))
        self._close_port()
        log.info("roboteq_closed", layer="drive", port=self.port, exchanges=self.exchanges,
                 distance_m=round(self.distance_m, 3))

    def __enter__(self) -> RoboteqDrive:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ----------------------------------------------------------------- motion

    def send(self, command: MotionCommand) -> None:
        """Command the wheels for ``command`` (clamped): two ``!S`` exchanges.

        After a fault or :meth:`stop` a zero command is a no-op and any other raises the
        fault again; the motors stay stopped.
        """
        v = min(max(command.v_mps, -self.max_speed_mps), self.max_speed_mps)
        w = min(max(command.omega_radps, -self.max_omega_radps), self.max_omega_radps)
        wanted = MotionCommand(v, w, command.stamp_s, command.mode)
        if self.fault is not None or self.stopped:
            self.command = MotionCommand(0.0, 0.0, command.stamp_s, command.mode)
            if v == 0.0 and w == 0.0:
                return
            raise self.fault or SensorError(f"roboteq on {self.port} is stopped")
        rpm = self.rpm_of(wanted)
        for channel, value in self._by_channel(rpm):
            self._command(f"!S {channel} {round(value)}")
        self.command = wanted

    def stop(self) -> None:
        """Emergency stop (``!EX``, best effort): the motors are off and commands ignored."""
        self.stopped = True
        self.command = MotionCommand(0.0, 0.0)
        self._write_quietly(encode_line("!EX"))

    def odometry(self) -> Pose:
        """Read the encoders (``?C``) and return the pose change since the previous call.

        The delta is in the frame of the previous pose (compose it onto that pose).
        """
        counts = self._read_counts()
        previous = self._counts if self._counts is not None else counts
        self._counts = counts
        left, right = (counter_delta(counts[i], previous[i]) * self.metres_per_count
                       for i in (0, 1))
        self.distance_m += abs(left + right) / 2.0
        return arc_delta(left, right, self.wheel_base_m)

    def battery_v(self) -> float:
        """The battery voltage (``?V``, second field, tenths of a volt)."""
        values = self._query("?V")
        if len(values) < 2:
            raise self._failed("?V", TelegramError(
                f"answer to '?V' has {len(values)} field(s), not 3", offset=2))
        return values[1] / 10.0

    def battery_fraction(self) -> float:
        """The battery charge estimated from its voltage, in [0, 1]."""
        volts = self.battery_v()
        span = self.battery_full_v - self.battery_empty_v
        return min(1.0, max(0.0, (volts - self.battery_empty_v) / span))

    def payload_present(self) -> bool | None:
        """Whether the payload switch (``?DI payload_input``) is closed; ``None``: none wired."""
        if self.payload_input is None:
            return None
        return bool(self._query(f"?DI {self.payload_input}")[0])

    # ----------------------------------------------------------------- I/O

    def _by_channel(self, wheels: tuple[float, float]) -> list[tuple[int, float]]:
        out = [(self.channels[i], self.signs[i] * wheels[i]) for i in (0, 1)]
        return sorted(out)

    def _read_counts(self) -> tuple[int, int]:
        values = self._query("?C")
        if len(values) != 2:
            raise self._failed("?C", TelegramError(
                f"answer to '?C' has {len(values)} field(s), not 2", offset=2))
        by_channel = {1: values[0], 2: values[1]}
        return (self.signs[0] * by_channel[self.channels[0]],
                self.signs[1] * by_channel[self.channels[1]])

    def _query(self, query: str) -> tuple[int, ...]:
        line = self._exchange(query)
        try:
            return parse_values(query, line)
        except TelegramError as exc:
            raise self._failed(query, exc) from None

    def _command(self, command: str) -> None:
        line = self._exchange(command)
        try:
            accepted = parse_ack(command, line)
        except TelegramError as exc:
            raise self._failed(command, exc) from None
        if not accepted:
            raise self._failed(command, SensorError(
                f"roboteq on {self.port} refused {command!r} (answer '-')"))

    def _exchange(self, text: str) -> bytes:
        """Send one line; return the controller's answer line (its echo skipped)."""
        if self._serial is None:
            raise SensorError("roboteq is not open; call open() first")
        if self.fault is not None:
            raise self.fault
        frame = encode_line(text)
        for attempt in range(1 + self.retries):
            if attempt:
                log.info("roboteq_retry", layer="drive", port=self.port, command=text,
                         attempt=attempt)
            line = self._attempt(text, frame)
            if line is not None:
                self.exchanges += 1
                return line
        raise self._failed(text, SensorError(
            f"roboteq on {self.port}: no answer to {text!r} within {self.timeout_s:g} s "
            f"({1 + self.retries} attempts): controller silent, motors stopped"))

    def _attempt(self, text: str, frame: bytes) -> bytes | None:
        try:
            self._serial.reset_input_buffer()  # a late answer must not pass for this one's
            self._serial.write(frame)
            self._serial.flush()
        except (serial.SerialException, OSError) as exc:
            raise self._failed(text, SensorError(f"roboteq port {self.port} failed: {exc}")
                               ) from None
        echo = frame[:-1]
        buffer = b""
        deadline = time.monotonic() + self.timeout_s
        while True:
            end = buffer.find(CR)
            while end >= 0:
                line, buffer = buffer[:end].strip(b"\n"), buffer[end + 1:]
                if line and line != echo:
                    return line
                end = buffer.find(CR)
            if len(buffer) > MAX_LINE:
                raise self._failed(text, TelegramError(
                    f"answer to {text!r} runs past {MAX_LINE} bytes without CR",
                    offset=MAX_LINE))
            if time.monotonic() >= deadline:
                return None
            try:
                buffer += self._serial.read(max(1, self._serial.in_waiting))
            except (serial.SerialException, OSError) as exc:
                raise self._failed(text, SensorError(
                    f"roboteq port {self.port} failed: {exc}")) from None

    def _failed(self, command: str, error: SensorError) -> SensorError:
        """Enter the safe state for ``error`` (raised by ``command``); return the error."""
        if "roboteq" not in str(error):  # a pure parser's error: say which controller
            if isinstance(error, TelegramError):
                text = str(error).removeprefix(f"byte {error.offset}: ")
                error = TelegramError(f"roboteq on {self.port}: {text}", offset=error.offset)
            else:
                error = SensorError(f"roboteq on {self.port}: {error}")
        if self.fault is None:
            self.fault = error
            self.command = MotionCommand(0.0, 0.0)
            self._write_quietly(encode_line("!EX"))
            log.error("roboteq_failed", layer="drive", port=self.port, command=command,
                      reason=str(error))
        return error

    def _write_quietly(self, frame: bytes) -> None:
        if self._serial is None:
            return
        try:
            self._serial.write(frame)
            self._serial.flush()
        except (serial.SerialException, OSError):
            pass

    def _close_port(self) -> None:
        try:
            if self._serial is not None:
                self._serial.close()
        except (serial.SerialException, OSError):
            pass
        self._serial = None


@hookimpl
def register_drives() -> list[type[Drive]]:
    """The RoboteQ serial motor-controller base."""
    return [RoboteqDrive]
