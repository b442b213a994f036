"""The device end of a serial line for device emulators (the SICK LMS and RoboteQ ones).

An :class:`EmulatorLine` is either a fresh pseudo-terminal (raw, the master end
non-blocking; the driver opens :attr:`device`, the slave's path) or a real port through
pyserial's ``serial_for_url`` (a USB adapter looped to the driver's). It reads and writes
bytes with a timeout and closes both ends; :class:`LineEmulator` is the thread and the
start/stop lifecycle around it. The emulator's protocol stays in the emulator.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import select
import termios
import threading
import time
import tty
from typing import Any, Self


class EmulatorLine:
    """One serial line, emulator side: a pty pair (``port`` None) or a pyserial port."""

    def __init__(self, port: str | None, *, baud: int, pty_speed: int | None = None) -> None:
        """``pty_speed``: a ``termios.B*`` constant the pty is set to (a driver that checks
        the line rate sees it); ``baud`` is the rate a real port is opened at."""
        self._serial: Any = None
        self._master: int | None = None
        self._slave: int | None = None
        if port is None:
            self._master, self._slave = os.openpty()
            tty.setraw(self._slave)
            if pty_speed is not None:
                attrs = termios.tcgetattr(self._slave)
                attrs[4] = attrs[5] = pty_speed
                termios.tcsetattr(self._slave, termios.TCSANOW, attrs)
            flags = fcntl.fcntl(self._master, fcntl.F_GETFL)
            fcntl.fcntl(self._master, fcntl.F_SETFL, flags | os.O_NONBLOCK)
            self.device = os.ttyname(self._slave)
        else:
            import serial

            self._serial = serial.serial_for_url(port, baudrate=baud, timeout=0)
            self.device = port

    @property
    def is_pty(self) -> bool:
        """The line is a pseudo-terminal (not a real port)."""
        return self._serial is None

    def peer_speed(self) -> int | None:
        """The ``termios.B*`` speed the driver set on the pty's slave end (None: a real
        port, which enforces its rate itself, or the line is closed)."""
        if self._slave is None:
            return None
        return int(termios.tcgetattr(self._slave)[5])

    def set_baud(self, baud: int) -> None:
        """Switch a real port to ``baud`` (a pty has no rate of its own to switch)."""
        if self._serial is not None:
            self._serial.baudrate = baud

    def read(self, timeout_s: float) -> bytes:
        """What arrived within ``timeout_s`` (``b""``: nothing)."""
        if self._serial is not None:
            self._serial.timeout = timeout_s
            return bytes(self._serial.read(max(1, self._serial.in_waiting)))
        assert self._master is not None
        ready, _, _ = select.select([self._master], [], [], timeout_s)
        if not ready:
            return b""
        try:
            return os.read(self._master, 4096)
        except (BlockingIOError, InterruptedError):
            return b""

    def write(self, data: bytes) -> int:
        """Send ``data``; returns how many bytes went out (a pty nobody reads fills up: the
        rest is lost, as on a line)."""
        if self._serial is not None:
            self._serial.write(data)
            return len(data)
        assert self._master is not None
        try:
            return os.write(self._master, data)
        except BlockingIOError:
            return 0

    def close(self) -> None:
        """Close both ends: the driver's reads then fail."""
        for fd in (self._master, self._slave):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._master = self._slave = None
        if self._serial is not None:
            self._serial.close()
            self._serial = None


class LineEmulator:
    """The thread and lifecycle of an emulator behind an :class:`EmulatorLine`.

    A subclass sets ``self._line`` and calls :meth:`_init_thread` in its constructor, and
    implements ``_run`` (its protocol loop, until ``self._stop`` is set); :meth:`_on_start`
    runs just before the thread starts. Use it as a context manager or start/stop it.
    """

    thread_name: str = "emulator"
    _line: EmulatorLine

    def _init_thread(self) -> None:
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _on_start(self) -> None:
        """Hook: reset clocks and the like before the thread starts."""

    def _run(self) -> None:
        raise NotImplementedError

    def start(self) -> Self:
        """Start the emulator thread; returns self."""
        if self._thread is None:
            self._on_start()
            self._thread = threading.Thread(target=self._run, name=self.thread_name,
                                            daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread and close the line: the driver's reads then fail."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        self._line.close()

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _read(self, timeout_s: float) -> bytes:
        return self._line.read(timeout_s)

    def serve(self) -> int:
        """The command-line run: print the device path a driver opens, emulate until
        Ctrl-C; exit status 0."""
        print(self._line.device, flush=True)
        with self, contextlib.suppress(KeyboardInterrupt):
            while True:
                time.sleep(1.0)
        return 0
