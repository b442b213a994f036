"""Start a private Mosquitto broker on a loopback port (tests, benchmarks, tools).

:class:`MosquittoBroker` writes a minimal config (listener on 127.0.0.1, anonymous access,
no persistence) into a folder, starts ``mosquitto -c`` and waits for the port; ``stop()``
ends that process (and only it). ``restart()`` stops and starts it on the same port, for
reconnection tests.
"""

from __future__ import annotations

import shutil
import socket
import subprocess
import time
from pathlib import Path

from executive.errors import NotBuiltError


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for_port(port: int, timeout_s: float = 10.0, host: str = "127.0.0.1") -> bool:
    """Whether something accepts connections on ``port`` within ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            with socket.create_connection((host, port), timeout=0.2):
                return True
        except OSError:
            time.sleep(0.05)
    return False


def mosquitto_binary() -> str | None:
    """The path of ``mosquitto`` (PATH or /usr/sbin), ``None`` if it is not installed."""
    return shutil.which("mosquitto") or (
        "/usr/sbin/mosquitto" if Path("/usr/sbin/mosquitto").exists() else None)


class MosquittoBroker:
    """A Mosquitto process of our own on ``127.0.0.1:port``."""

    def __init__(self, folder: str | Path, *, port: int | None = None) -> None:
        binary = mosquitto_binary()
        if binary is None:
            raise NotBuiltError("mosquitto is not installed (run scripts/install-system-deps)")
        self.binary = binary
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.port = port or free_port()
        self.config = self.folder / "mosquitto.conf"
        self.config.write_text(
            f"listener {self.port} 127.0.0.1\nallow_anonymous true\npersistence false\n"
            "max_queued_messages 100000\nlog_dest stderr\nlog_type error\n", encoding="utf-8")
        self.process: subprocess.Popen[bytes] | None = None

    @property
    def url(self) -> str:
        """``mqtt://127.0.0.1:<port>``."""
        return f"mqtt://127.0.0.1:{self.port}"

    def start(self) -> MosquittoBroker:
        """Start the broker and wait for its port; RuntimeError if it does not come up."""
        log = open(self.folder / "mosquitto.log", "ab")  # noqa: SIM115 - owned by the process
        self.process = subprocess.Popen([self.binary, "-c", str(self.config)],
                                        stdout=log, stderr=log)
        log.close()
        if not wait_for_port(self.port):
            self.stop()
            raise RuntimeError(f"mosquitto did not listen on port {self.port}")
        return self

    def stop(self) -> None:
        """Terminate the broker process (kill it if it does not stop in 5 s)."""
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self.process = None

    def restart(self) -> None:
        """Stop and start again on the same port."""
        self.stop()
        self.start()

    def __enter__(self) -> MosquittoBroker:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
