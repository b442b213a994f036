"""Mosquitto for the fleet: a private broker (tests, benchmarks, tools) and its logins.

:class:`MosquittoBroker` writes a minimal config (listener on 127.0.0.1, no persistence;
anonymous access, or with :class:`BrokerLogins` only the fleet's users under an ACL) into
a folder, starts ``mosquitto -c`` and waits for the port; ``stop()`` ends that process
(and only it). ``restart()`` stops and starts it on the same port, for reconnection tests.

:func:`write_fleet_logins` makes what a real Mosquitto needs to lock the fleet in: a user
per robot (``<manufacturer>-<serial>``) that may publish only its own VDA 5050 topics and
read only its own ``order`` and ``instantActions``, a server user for everything, a user
for the door and elevator controllers; a hashed password file (``mosquitto_passwd``), the
ACL file, and one credentials file per user (mode 0600) for ``--mqtt-credentials``.
"""

from __future__ import annotations

import getpass
import os
import secrets
import shutil
import socket
import subprocess
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from executive.errors import NotBuiltError, UserError

#: The users of :func:`write_fleet_logins` besides the robots.
SERVER_USER = "ariadne-server"
DEVICES_USER = "ariadne-devices"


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


@dataclass(frozen=True)
class BrokerLogins:
    """The files of :func:`write_fleet_logins`: the broker's password and ACL files and a
    credentials file per user (username on line 1, password on line 2)."""

    password_file: Path
    acl_file: Path
    credentials: dict[str, Path]


def robot_user(manufacturer: str, serial: str) -> str:
    """The broker user of a robot."""
    return f"{manufacturer}-{serial}"


def fleet_acl(robots: Iterable[tuple[str, str]], *, interface: str = "uagv",
              major: str = "v2") -> str:
    """A Mosquitto ACL for the server, the device controllers and ``robots`` (pairs of
    manufacturer and serial): each robot writes only its own state, visualization,
    connection and factsheet and reads only its own order and instantActions."""
    lines = [f"user {SERVER_USER}", f"topic readwrite {interface}/#", "topic readwrite ariadne/#",
             "", f"user {DEVICES_USER}", "topic read ariadne/v1/devices/+/+/command",
             "topic write ariadne/v1/devices/+/+/state", ""]
    for manufacturer, serial in robots:
        for part in (manufacturer, serial):
            if not part or any(c in part for c in "/#+ \n\r\t"):
                raise UserError(f"robot {manufacturer!r}/{serial!r}: not a topic level")
        base = f"{interface}/{major}/{manufacturer}/{serial}"
        lines += [f"user {robot_user(manufacturer, serial)}"]
        lines += [f"topic write {base}/{leaf}"
                  for leaf in ("state", "visualization", "connection", "factsheet")]
        lines += [f"topic read {base}/order", f"topic read {base}/instantActions",
                  "topic write ariadne/v1/devices/+/+/command",
                  "topic read ariadne/v1/devices/+/+/state", ""]
    return "\n".join(lines)


def write_fleet_logins(folder: str | Path, robots: Iterable[tuple[str, str]]) -> BrokerLogins:
    """Make the broker logins of a fleet in ``folder`` (see the module docstring): random
    passwords, hashed into ``passwords`` by ``mosquitto_passwd``, the ACL in ``acl``, and
    ``<user>.credentials`` per user. NotBuiltError without ``mosquitto_passwd``."""
    tool = shutil.which("mosquitto_passwd")
    if tool is None:
        raise NotBuiltError("mosquitto_passwd is not installed (run scripts/install-system-deps)")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    robots = list(robots)
    users = [SERVER_USER, DEVICES_USER] + [robot_user(m, s) for m, s in robots]
    password_file = folder / "passwords"
    password_file.unlink(missing_ok=True)
    credentials: dict[str, Path] = {}
    for user in users:
        password = secrets.token_urlsafe(18)
        flags = ["-c"] if not password_file.exists() else []
        subprocess.run([tool, "-b", *flags, str(password_file), user, password], check=True,
                       capture_output=True)
        path = folder / f"{user}.credentials"
        path.touch(mode=0o600)
        os.chmod(path, 0o600)
        path.write_text(f"{user}\n{password}\n", encoding="utf-8")
        credentials[user] = path
    acl_file = folder / "acl"
    acl_file.write_text(fleet_acl(robots), encoding="utf-8")
    return BrokerLogins(password_file, acl_file, credentials)


class MosquittoBroker:
    """A Mosquitto process of our own on ``127.0.0.1:port`` (with ``logins``: only those
    users, under their ACL; with ``tls`` = (CA, certificate, key) files: TLS only, at
    ``mqtts://``)."""

    def __init__(self, folder: str | Path, *, port: int | None = None,
                 logins: BrokerLogins | None = None,
                 tls: tuple[Path, Path, Path] | None = None) -> None:
        binary = mosquitto_binary()
        if binary is None:
            raise NotBuiltError("mosquitto is not installed (run scripts/install-system-deps)")
        self.binary = binary
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.port = port or free_port()
        self.config = self.folder / "mosquitto.conf"
        # run as root, mosquitto would become user "mosquitto", who cannot read our files
        access = ("allow_anonymous true\n" if logins is None else
                  f"allow_anonymous false\npassword_file {logins.password_file}\n"
                  f"acl_file {logins.acl_file}\n")
        self.tls = tls is not None
        if tls is not None:
            access += f"cafile {tls[0]}\ncertfile {tls[1]}\nkeyfile {tls[2]}\n"
        if logins is not None or tls is not None:
            access += f"user {getpass.getuser()}\n"
        self.config.write_text(
            f"listener {self.port} 127.0.0.1\n{access}persistence false\n"
            "max_queued_messages 100000\nlog_dest stderr\nlog_type error\n", encoding="utf-8")
        self.process: subprocess.Popen[bytes] | None = None

    @property
    def url(self) -> str:
        """``mqtt://127.0.0.1:<port>`` (``mqtts://`` with TLS)."""
        return f"{'mqtts' if self.tls else 'mqtt'}://127.0.0.1:{self.port}"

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


def make_test_certificates(folder: str | Path) -> tuple[Path, Path, Path]:
    """A throw-away CA and a broker certificate for 127.0.0.1 signed by it, made with
    ``openssl`` (tests and benchmarks): ``(CA, certificate, key)``; NotBuiltError without
    openssl."""
    if shutil.which("openssl") is None:
        raise NotBuiltError("openssl is not installed")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    ca_key, ca, key, csr, cert = (folder / n for n in ("ca.key", "ca.pem", "broker.key",
                                                      "broker.csr", "broker.pem"))
    ext = folder / "san.ext"
    ext.write_text("subjectAltName=IP:127.0.0.1\n", encoding="utf-8")
    for command in (
            ["req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", ca_key, "-out", ca,
             "-days", "2", "-subj", "/CN=ariadne test CA"],
            ["req", "-newkey", "rsa:2048", "-nodes", "-keyout", key, "-out", csr,
             "-subj", "/CN=127.0.0.1"],
            ["x509", "-req", "-in", csr, "-CA", ca, "-CAkey", ca_key, "-CAcreateserial",
             "-out", cert, "-days", "2", "-extfile", ext]):
        subprocess.run(["openssl", *map(str, command)], check=True, capture_output=True)
    return ca, cert, key
