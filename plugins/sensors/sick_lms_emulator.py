"""A simulated SICK LMS 2xx that speaks the telegram protocol on a serial line.

:class:`LmsEmulator` runs in a thread on the master side of a pseudo-terminal pair; the driver
(:class:`plugins.sensors.sick_lms.SickLmsSensor`) opens the slave device, whose name is
:attr:`LmsEmulator.device`, through real pyserial. It answers every command the driver uses
(0x20 operating mode incl. installation mode and baud switches, 0x31 status, 0x3B angular
variant, 0x74 / 0x77 configuration) with ACK + reply, NAKs telegrams with a bad CRC, and in
continuous mode streams 0xB0 telegrams, at the scanner's own rate or as fast as asked.

Baud rates: termios does not enforce a baud rate on a pty, so the emulator enforces it in
the protocol: it keeps its own rate (9600 at power-on, switched after the reply to a baud
command) and compares it with the rate the driver set on the slave (``tcgetattr``). While
they differ, what it receives is treated as framing garbage and what it sends arrives as
random bytes, as on a real line.

Faults for tests: line noise on the stream (``noise``: the share of 0xB0 telegrams hit by
random bytes, bit flips, cut frames or wrong lengths), :meth:`LmsEmulator.nak_next`,
:meth:`LmsEmulator.ignore_next`, :meth:`LmsEmulator.pause` (a silent scanner) and
:meth:`LmsEmulator.stop` (the line goes away).

Without hardware: ``python -m plugins.sensors.sick_lms_emulator`` prints the device to give
the driver (``port=``) and runs until interrupted.
"""

from __future__ import annotations

import argparse
import math
import termios
import time
from collections.abc import Callable, Sequence

import numpy as np
import structlog

from executive.emulator_line import EmulatorLine, LineEmulator
from executive.logs import configure_logging
from plugins.sensors.sick_lms import (
    ACK,
    BAUD_MODES,
    CMD_GET_CONFIG,
    CMD_MODE,
    CMD_SET_CONFIG,
    CMD_STATUS,
    CMD_VARIANT,
    CONFIG_MODE_INDEX,
    CONFIG_UNIT_INDEX,
    FIELD_A,
    FIELD_B,
    INSTALLATION_PASSWORD,
    MODE_CONTINUOUS,
    MODE_INSTALLATION,
    MODE_STOP_CONTINUOUS,
    NAK,
    REPLY_BIT,
    UNIT_CODES,
    Telegram,
    decode_telegrams,
    encode_measurement,
    encode_telegram,
    scan_rate_hz,
)

log = structlog.get_logger()

RangesFn = Callable[[float, np.ndarray], np.ndarray]
FlagsFn = Callable[[np.ndarray], np.ndarray]

NOISE_KINDS = ("random", "bitflip", "cut", "length")
SOFTWARE_VERSION = b"V02.30 "
#: Beams -> (field of view deg, resolution in 1/100 deg) of the power-on variant.
_VARIANT_OF_BEAMS = {361: (180, 50), 181: (180, 100), 401: (100, 25), 201: (100, 50),
                     101: (100, 100)}
_VALID_VARIANTS = set(_VARIANT_OF_BEAMS.values())
_BAUD_OF_MODE = {mode: baud for baud, mode in BAUD_MODES.items()}
_TERMIOS_BAUD = {
    getattr(termios, f"B{rate}"): rate
    for rate in (1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400, 500000)
    if hasattr(termios, f"B{rate}")
}
_CONFIG_BLOCK_LEN = 34


def corridor_ranges(
    t_s: float, angles_rad: np.ndarray, *, half_width_m: float = 1.2, length_m: float = 30.0
) -> np.ndarray:
    """Ranges (m) from the middle of a straight corridor: side walls and a far end wall.

    Beams towards the far end exceed the 8 m range of the mm unit and come back as no
    return. ``t_s`` is unused (a static scene).
    """
    del t_s
    s, c = np.sin(angles_rad), np.cos(angles_rad)
    with np.errstate(divide="ignore"):
        side = np.where(np.abs(s) > 1e-9, half_width_m / np.abs(s), np.inf)
        end = np.where(c > 1e-9, length_m / c, np.inf)
    return np.minimum(side, end)


def default_flags(ranges_m: np.ndarray) -> np.ndarray:
    """Field bits as a configured LMS would set them: A within 0.5 m, B within 1.0 m."""
    flags = np.zeros(ranges_m.shape, dtype=np.uint8)
    with np.errstate(invalid="ignore"):
        flags[ranges_m < 1.0] |= FIELD_B
        flags[ranges_m < 0.5] |= FIELD_A
    return flags


class LmsEmulator(LineEmulator):
    """A simulated LMS 2xx on a pty (``port=None``) or on a pyserial port/URL.

    ``beams`` picks the power-on angular variant (361: 180 deg at 0.5 deg, ...); 0x3B changes
    it. ``ranges_fn(t_s, angles_rad) -> ranges_m`` gives the scene (``inf`` no return,
    ``nan`` an error code); ``flags_fn(ranges_m)`` the field bits. ``noise`` is the share of
    streamed telegrams corrupted (kinds from ``noise_kinds``). ``scan_rate_hz`` ``None``
    paces the stream like the scanner (rotation and line limited), a number sets the rate.
    ``unit`` is the power-on measuring unit; ``seed`` makes noise reproducible.
    """

    thread_name = "lms-emulator"

    def __init__(
        self,
        port: str | None = None,
        *,
        beams: int = 361,
        ranges_fn: RangesFn | None = None,
        flags_fn: FlagsFn | None = default_flags,
        noise: float = 0.0,
        noise_kinds: Sequence[str] = NOISE_KINDS,
        scan_rate_hz: float | None = None,
        address: int = 0,
        unit: str = "mm",
        baud: int = 9600,
        seed: int = 0,
    ) -> None:
        if beams not in _VARIANT_OF_BEAMS:
            raise ValueError(f"an LMS variant has {sorted(_VARIANT_OF_BEAMS)} beams, not {beams}")
        if not 0.0 <= noise <= 1.0:
            raise ValueError(f"noise {noise} is outside [0, 1]")
        unknown = set(noise_kinds) - set(NOISE_KINDS)
        if unknown or not noise_kinds:
            raise ValueError(f"noise kinds must be among {NOISE_KINDS}, got {list(noise_kinds)}")
        self.variant = _VARIANT_OF_BEAMS[beams]
        self.ranges_fn = ranges_fn or corridor_ranges
        self.flags_fn = flags_fn
        self.noise = noise
        self.noise_kinds = tuple(noise_kinds)
        self.scan_rate_hz = scan_rate_hz
        self.address = address
        self.baud = baud
        self.mode = MODE_STOP_CONTINUOUS
        self.config = bytearray(_CONFIG_BLOCK_LEN)
        self.config[CONFIG_UNIT_INDEX] = UNIT_CODES[unit]
        # observable state for tests
        self.commands: list[int] = []
        self.frames_sent = 0
        self.frames_corrupted = 0
        self.naks_sent = 0
        self.garbled_rx_bytes = 0
        self.dropped_bytes = 0
        self._rng = np.random.default_rng(seed)
        self._nak_budget = 0
        self._ignore_budget = 0
        self._paused = False
        self._rx = b""
        self._init_thread()
        self._t0 = time.monotonic()
        self._next_scan = 0.0
        self._line = EmulatorLine(port, baud=baud, pty_speed=termios.B9600)
        self.device = self._line.device

    # ----------------------------------------------------------------- control

    @property
    def unit(self) -> str:
        """Measuring unit of the current configuration ("mm" or "cm")."""
        return "mm" if self.config[CONFIG_UNIT_INDEX] == UNIT_CODES["mm"] else "cm"

    @property
    def resolution_deg(self) -> float:
        """Angular resolution of the current variant."""
        return self.variant[1] / 100.0

    @property
    def beams(self) -> int:
        """Number of values per scan in the current variant."""
        return self.variant[0] * 100 // self.variant[1] + 1

    @property
    def streaming(self) -> bool:
        """Whether continuous output of all values is on."""
        return self.mode == MODE_CONTINUOUS

    def angles_rad(self) -> np.ndarray:
        """Beam angles of the current variant (REP 103, counter-clockwise)."""
        half = math.radians(self.variant[0]) / 2.0
        return np.linspace(-half, half, self.beams)

    def nak_next(self, count: int = 1) -> None:
        """Answer the next ``count`` good telegrams with NAK instead of executing them."""
        self._nak_budget += count

    def ignore_next(self, count: int = 1) -> None:
        """Ignore the next ``count`` good telegrams (no ACK, no reply)."""
        self._ignore_budget += count

    def pause(self) -> None:
        """Go silent: no replies, no stream (the line stays open)."""
        self._paused = True

    def resume(self) -> None:
        """Undo :meth:`pause`."""
        self._paused = False

    # ----------------------------------------------------------------- the line

    def _peer_baud(self) -> int | None:
        if not self._line.is_pty:
            return self.baud  # a real line enforces the rate itself
        speed = self._line.peer_speed()
        return None if speed is None else _TERMIOS_BAUD.get(speed)

    def _write(self, data: bytes) -> None:
        if self._peer_baud() != self.baud:
            data = self._rng.integers(0, 256, len(data), dtype=np.uint8).tobytes()
        written = self._line.write(data)
        self.dropped_bytes += len(data) - written  # nobody reading: the bytes are lost

    # ----------------------------------------------------------------- the loop

    def _run(self) -> None:
        bound = log.bind(layer="I", emulator="sick_lms", device=self.device)
        bound.info("lms_emulator_started")
        try:
            while not self._stop.is_set():
                wait = 0.05
                if self.streaming and not self._paused:
                    wait = max(0.0, min(wait, self._next_scan - time.monotonic()))
                data = self._read(wait)
                if data:
                    self._on_bytes(data)
                if self.streaming and not self._paused and time.monotonic() >= self._next_scan:
                    self._send_scan()
        except OSError as exc:  # the line was closed under us
            if not self._stop.is_set():
                bound.warning("lms_emulator_line_failed", reason=str(exc))
        bound.info("lms_emulator_stopped", frames_sent=self.frames_sent,
                   frames_corrupted=self.frames_corrupted)

    def _on_bytes(self, data: bytes) -> None:
        if self._paused:
            return
        if self._peer_baud() != self.baud:
            self.garbled_rx_bytes += len(data)
            return
        telegrams, self._rx = decode_telegrams(self._rx + data)
        for tel in telegrams:
            if tel.address & REPLY_BIT or tel.address != self.address:
                continue
            if not tel.crc_ok:
                self.naks_sent += 1
                self._write(bytes((NAK,)))
                continue
            self._execute(tel)

    def _execute(self, tel: Telegram) -> None:
        self.commands.append(tel.command)
        if self._nak_budget > 0:
            self._nak_budget -= 1
            self.naks_sent += 1
            self._write(bytes((NAK,)))
            return
        if self._ignore_budget > 0:
            self._ignore_budget -= 1
            return
        answer = self._answer(tel)
        if answer is None:
            self.naks_sent += 1
            self._write(bytes((NAK,)))
            return
        data, after = answer
        reply = encode_telegram(REPLY_BIT | self.address,
                                bytes((tel.command | REPLY_BIT,)) + data + bytes((self._status(),)))
        self._write(bytes((ACK,)) + reply)
        if after is not None:
            after()

    def _status(self) -> int:
        return 0x00  # no error, no contamination

    def _answer(self, tel: Telegram) -> tuple[bytes, Callable[[], None] | None] | None:
        """Reply data (without command and status) and what to do after sending it."""
        data = tel.data
        if tel.command == CMD_STATUS:
            return SOFTWARE_VERSION + bytes((self.mode, 0x00)), None
        if tel.command == CMD_MODE and data:
            return self._change_mode(data[0], data[1:])
        if tel.command == CMD_VARIANT and len(data) >= 4:
            wanted = (data[0] | data[1] << 8, data[2] | data[3] << 8)
            ok = wanted in _VALID_VARIANTS
            if ok:
                self.variant = wanted
            angle, res = self.variant
            return bytes((int(ok), angle & 0xFF, angle >> 8, res & 0xFF, res >> 8)), None
        if tel.command == CMD_GET_CONFIG:
            return bytes(self.config), None
        if tel.command == CMD_SET_CONFIG and len(data) == len(self.config):
            ok = (self.mode == MODE_INSTALLATION and data[CONFIG_UNIT_INDEX] in (0, 1)
                  and data[CONFIG_MODE_INDEX] in (0x00, 0x02))
            if ok:
                self.config[:] = data
            return bytes((int(ok),)) + bytes(self.config), None
        return None

    def _change_mode(
        self, mode: int, password: bytes
    ) -> tuple[bytes, Callable[[], None] | None]:
        if mode == MODE_INSTALLATION:
            if password != INSTALLATION_PASSWORD:
                return b"\x01", None
            self.mode = MODE_INSTALLATION
            return b"\x00", None
        if mode == MODE_CONTINUOUS:
            self.mode = MODE_CONTINUOUS
            self._next_scan = time.monotonic()
            return b"\x00", None
        if mode == MODE_STOP_CONTINUOUS:
            self.mode = MODE_STOP_CONTINUOUS
            return b"\x00", None
        if mode in _BAUD_OF_MODE:
            new = _BAUD_OF_MODE[mode]
            return b"\x00", lambda: self._set_baud(new)
        return b"\x01", None

    def _set_baud(self, baud: int) -> None:
        self.baud = baud
        self._line.set_baud(baud)

    # ----------------------------------------------------------------- the stream

    def _period_s(self) -> float:
        if self.scan_rate_hz is not None:
            return 1.0 / self.scan_rate_hz
        return 1.0 / scan_rate_hz(beams=self.beams, resolution_deg=self.resolution_deg,
                                  baud=self.baud)

    def _send_scan(self) -> None:
        now = time.monotonic()
        angles = self.angles_rad()
        ranges = np.asarray(self.ranges_fn(now - self._t0, angles), dtype=np.float64)
        flags = self.flags_fn(ranges) if self.flags_fn is not None else None
        payload = encode_measurement(ranges, unit=self.unit, flags=flags,
                                     measuring_mode=self.config[CONFIG_MODE_INDEX],
                                     status=self._status())
        frame = encode_telegram(REPLY_BIT | self.address, payload)
        if self.noise and self._rng.random() < self.noise:
            frame = self._corrupt(frame)
            self.frames_corrupted += 1
        self._write(frame)
        self.frames_sent += 1
        period = self._period_s()
        self._next_scan = max(self._next_scan + period, now - period)

    def _corrupt(self, frame: bytes) -> bytes:
        kind = self.noise_kinds[int(self._rng.integers(len(self.noise_kinds)))]
        rng = self._rng
        if kind == "random":
            junk = rng.integers(0, 256, int(rng.integers(1, 48)), dtype=np.uint8).tobytes()
            return junk + frame
        if kind == "bitflip":
            out = bytearray(frame)
            pos = int(rng.integers(1, len(out)))
            out[pos] ^= 1 << int(rng.integers(8))
            return bytes(out)
        if kind == "cut":
            return frame[: int(rng.integers(1, len(frame)))]
        out = bytearray(frame)  # "length": the LEN field lies
        wrong = int(rng.integers(1, 813))
        out[2], out[3] = wrong & 0xFF, wrong >> 8
        return bytes(out)


def main(argv: Sequence[str] | None = None) -> int:
    """Run an emulator on a new pty until interrupted; print the device for the driver."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--beams", type=int, default=361)
    parser.add_argument("--noise", type=float, default=0.0)
    parser.add_argument("--rate-hz", type=float, default=None)
    args = parser.parse_args(argv)
    configure_logging(level="warning")  # stdout carries only the device name
    return LmsEmulator(beams=args.beams, noise=args.noise, scan_rate_hz=args.rate_hz).serve()


if __name__ == "__main__":
    raise SystemExit(main())
