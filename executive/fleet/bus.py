"""Message buses: one interface, an in-process transport and MQTT (paho-mqtt 2.x).

A :class:`MessageBus` publishes JSON payloads (dicts) on MQTT-style topics and delivers them
to callbacks subscribed with MQTT patterns (``+`` one level, ``#`` the rest). Both
transports carry exactly the same topics and JSON texts, so the server, the robots and the
simulation do not know which one they run on.

* :class:`InProcessBus` — the embedded default: synchronous delivery in the publisher's
  thread, retained messages, a last will published by :meth:`InProcessBus.drop` (a broken
  connection), never by :meth:`close`.
* :class:`MqttBus` — a real broker (Mosquitto) at ``mqtt://host:port`` or, with TLS,
  ``mqtts://host:port``: QoS 1, a last will (the VDA 5050 ``connection``
  CONNECTIONBROKEN), automatic reconnection with exponential backoff and
  re-subscription; a username and password (:class:`BrokerAuth`: from a file or the
  environment, never from the command line, never logged) and CA or client certificates.

A payload that is not a JSON object, is larger than :data:`MAX_PAYLOAD_BYTES` or nests
deeper than :data:`MAX_PAYLOAD_DEPTH` is logged as ``message_dropped`` (topic and reason,
never the payload) and dropped; an exception in a callback is logged as
``callback_failed`` and never reaches the transport, so one hostile message cannot stop
the bus thread of the server or of a robot.
"""

from __future__ import annotations

import abc
import json
import os
import ssl
import threading
import time
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlparse

import structlog

from executive.datatypes import Secret
from executive.errors import UserError

log = structlog.get_logger()

Callback = Callable[[str, dict[str, Any]], None]

#: Largest payload decoded (bytes); a VDA 5050 order of a thousand nodes is far below it.
MAX_PAYLOAD_BYTES = 2 * 1024 * 1024
#: Deepest nesting of lists and objects decoded (VDA 5050 messages nest about 6 deep).
MAX_PAYLOAD_DEPTH = 32


def _nesting(value: Any, limit: int) -> bool:
    """Whether ``value`` nests at most ``limit`` lists/objects deep (iteratively)."""
    stack = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children = item.values()
        elif isinstance(item, list):
            children = item
        else:
            continue
        if depth > limit:
            return False
        stack.extend((child, depth + 1) for child in children
                     if isinstance(child, dict | list))
    return True


def _openings(raw: bytes | str) -> int:
    """How many ``[`` and ``{`` the text holds: a bound on its nesting, counted in C (a
    small state message is never walked)."""
    if isinstance(raw, str):
        return raw.count("[") + raw.count("{")
    return raw.count(b"[") + raw.count(b"{")


def topic_matches(pattern: str, topic: str) -> bool:
    """Whether MQTT ``pattern`` (with ``+`` and ``#``) matches ``topic``."""
    p_parts, t_parts = pattern.split("/"), topic.split("/")
    for i, part in enumerate(p_parts):
        if part == "#":
            return True
        if i >= len(t_parts):
            return False
        if part != "+" and part != t_parts[i]:
            return False
    return len(p_parts) == len(t_parts)


def decode_payload(topic: str, raw: bytes | str) -> dict[str, Any] | None:
    """The JSON object in ``raw``, or ``None`` (logged as ``message_dropped``)."""
    if len(raw) > MAX_PAYLOAD_BYTES:
        log.warning("message_dropped", layer="fleet", topic=topic,
                    reason=f"payload larger than {MAX_PAYLOAD_BYTES} bytes")
        return None
    try:
        value = json.loads(raw)
    except (ValueError, UnicodeDecodeError):
        log.warning("message_dropped", layer="fleet", topic=topic, reason="not JSON")
        return None
    except RecursionError:  # the C decoder recurses once per level: "[[[[..." of 100,000
        log.warning("message_dropped", layer="fleet", topic=topic,
                    reason=f"nested deeper than {MAX_PAYLOAD_DEPTH}")
        return None
    if _openings(raw) > MAX_PAYLOAD_DEPTH and not _nesting(value, MAX_PAYLOAD_DEPTH):
        log.warning("message_dropped", layer="fleet", topic=topic,
                    reason=f"nested deeper than {MAX_PAYLOAD_DEPTH}")
        return None
    if not isinstance(value, dict):
        log.warning("message_dropped", layer="fleet", topic=topic,
                    reason="payload is not a JSON object")
        return None
    return value


def _deliver(callback: Callback, topic: str, payload: dict[str, Any]) -> bool:
    """Call ``callback``; False (logged as ``callback_failed``) if it raised."""
    try:
        callback(topic, payload)
    except Exception as error:  # a subscriber's bug must not kill the transport
        log.error("callback_failed", layer="fleet", topic=topic, error=type(error).__name__)
        return False
    return True


@dataclass(frozen=True)
class Will:
    """A last will: published by the broker (or the in-process bus) on a broken link."""

    topic: str
    payload: dict[str, Any]
    retain: bool = False


class MessageBus(abc.ABC):
    """Publish/subscribe of JSON objects on MQTT-style topics.

    ``dropped`` counts the messages this client received and dropped undecoded (not a JSON
    object, too large, too deep), ``callback_failures`` the callbacks that raised; both
    for ``/api/health``.
    """

    dropped: int = 0
    callback_failures: int = 0

    def _received(self, callback: Callback, topic: str, raw: bytes | str) -> None:
        """Decode ``raw`` and hand it to ``callback``, counting what goes wrong."""
        payload = decode_payload(topic, raw)
        if payload is None:
            self.dropped += 1
        elif not _deliver(callback, topic, payload):
            self.callback_failures += 1

    @abc.abstractmethod
    def connect(self) -> None:
        """Open the transport (idempotent)."""

    @abc.abstractmethod
    def close(self) -> None:
        """Close the transport cleanly (no last will)."""

    @abc.abstractmethod
    def publish(self, topic: str, payload: dict[str, Any], *, retain: bool = False) -> None:
        """Send ``payload`` (a JSON-serialisable dict) on ``topic``."""

    @abc.abstractmethod
    def subscribe(self, pattern: str, callback: Callback) -> None:
        """Call ``callback(topic, payload)`` for every message matching ``pattern``."""

    @abc.abstractmethod
    def set_will(self, topic: str, payload: dict[str, Any], *, retain: bool = False) -> None:
        """Set the last will, published if this client's connection breaks."""


class InProcessBus(MessageBus):
    """The embedded bus: synchronous delivery, same topics and JSON payloads as MQTT.

    One :class:`InProcessBus` is the shared "broker"; :meth:`client` gives per-sender views
    with their own last will (like separate MQTT clients).
    """

    def __init__(self, *, _hub: InProcessBus | None = None) -> None:
        self._hub = _hub or self
        if _hub is None:
            self._subs: list[tuple[str, Callback, InProcessBus]] = []
            self._retained: dict[str, str] = {}
            self._lock = threading.RLock()
        self._will: Will | None = None
        self.connected = False

    def client(self) -> InProcessBus:
        """A new client of the same in-process broker."""
        return InProcessBus(_hub=self._hub)

    def connect(self) -> None:
        """Mark the client connected."""
        self.connected = True

    def close(self) -> None:
        """Disconnect cleanly: drop subscriptions, no last will."""
        self._leave()

    def drop(self) -> None:
        """Simulate a broken link: the last will is published, subscriptions end."""
        will = self._will
        self._leave()
        if will is not None:
            self._hub._dispatch(will.topic, json.dumps(will.payload), will.retain)

    def _leave(self) -> None:
        hub = self._hub
        with hub._lock:
            hub._subs = [s for s in hub._subs if s[2] is not self]
        self.connected = False

    def publish(self, topic: str, payload: dict[str, Any], *, retain: bool = False) -> None:
        """Deliver ``payload`` to every matching subscriber now, in this thread."""
        self._hub._dispatch(topic, json.dumps(payload), retain)

    def publish_raw(self, topic: str, raw: bytes | str) -> None:
        """Deliver raw bytes (tests: malformed payloads)."""
        self._hub._dispatch(topic, raw, False)

    def _dispatch(self, topic: str, text: bytes | str, retain: bool) -> None:
        with self._lock:
            if retain:
                self._retained[topic] = text if isinstance(text, str) else text.decode()
            targets = [(cb, c) for p, cb, c in self._subs if topic_matches(p, topic)]
        for callback, client in targets:
            client._received(callback, topic, text)  # each subscriber gets its own copy

    def subscribe(self, pattern: str, callback: Callback) -> None:
        """Subscribe; retained messages matching ``pattern`` are delivered at once."""
        hub = self._hub
        with hub._lock:
            hub._subs.append((pattern, callback, self))
            retained = [(t, v) for t, v in hub._retained.items() if topic_matches(pattern, t)]
        for topic, text in retained:
            self._received(callback, topic, text)

    def set_will(self, topic: str, payload: dict[str, Any], *, retain: bool = False) -> None:
        """Set the last will published by :meth:`drop`."""
        self._will = Will(topic, dict(payload), retain)


#: Environment variables of the broker login (when no credentials file is given).
USERNAME_VARIABLE = "ARIADNE_MQTT_USERNAME"
PASSWORD_VARIABLE = "ARIADNE_MQTT_PASSWORD"


def parse_broker_url(url: str) -> tuple[str, int]:
    """``mqtt://host:port`` (port default 1883) or ``mqtts://host:port`` (TLS, default
    8883) as ``(host, port)``; UserError otherwise, and for a URL that carries a user or
    password (they belong in a credentials file or the environment)."""
    parsed = urlparse(url)
    if parsed.scheme not in ("mqtt", "mqtts") or not parsed.hostname:
        raise UserError(f"broker URL {url!r} is not mqtt://host:port or mqtts://host:port")
    if parsed.username is not None or parsed.password is not None:
        raise UserError("the broker URL must not carry a user or password: give them in a "
                        f"credentials file or in {USERNAME_VARIABLE} / {PASSWORD_VARIABLE}")
    try:
        port = parsed.port or (8883 if parsed.scheme == "mqtts" else 1883)
    except ValueError:
        raise UserError(f"broker URL {url!r} has a bad port") from None
    return parsed.hostname, port


@dataclass(frozen=True)
class BrokerAuth:
    """How a client logs in to the broker: a username and password, certificates.

    The password is a :class:`~executive.datatypes.Secret` (never printed). ``ca_file``
    verifies the broker's certificate (default: the system's CAs) on ``mqtts://``;
    ``cert_file`` / ``key_file`` are a client certificate for brokers that ask for one.
    """

    username: str | None = None
    password: Secret | None = field(default=None, repr=False)
    ca_file: Path | None = None
    cert_file: Path | None = None
    key_file: Path | None = None

    @classmethod
    def load(cls, *, credentials: Path | None = None, ca_file: Path | None = None,
             cert_file: Path | None = None, key_file: Path | None = None,
             environ: Mapping[str, str] | None = None) -> BrokerAuth:
        """The login from ``credentials`` (a file: the username on its first line, the
        password on its second) or else the environment (:data:`USERNAME_VARIABLE`,
        :data:`PASSWORD_VARIABLE`); UserError naming the file for a bad one."""
        env = os.environ if environ is None else environ
        username: str | None = env.get(USERNAME_VARIABLE) or None
        password: str | None = env.get(PASSWORD_VARIABLE) or None
        if credentials is not None:
            try:
                lines = credentials.read_text(encoding="utf-8").splitlines()
            except (OSError, UnicodeDecodeError) as error:
                raise UserError(f"{credentials}: cannot read the broker credentials "
                                f"({type(error).__name__})") from None
            if len(lines) < 2 or not lines[0].strip() or not lines[1]:
                raise UserError(f"{credentials}:1: a credentials file holds the username "
                                "on its first line and the password on its second")
            username, password = lines[0].strip(), lines[1]
        if password is not None and username is None:
            raise UserError(f"a broker password without a username ({USERNAME_VARIABLE})")
        for label, path in (("CA", ca_file), ("certificate", cert_file), ("key", key_file)):
            if path is not None and not path.is_file():
                raise UserError(f"{path}: no such {label} file")
        if (cert_file is None) != (key_file is None):
            raise UserError("a client certificate needs both --mqtt-cert and --mqtt-key")
        return cls(username, Secret(password) if password is not None else None, ca_file,
                   cert_file, key_file)


class MqttBus(MessageBus):
    """MQTT through paho-mqtt 2.x (callback API version 2), QoS 1, reconnect with backoff.

    ``connect()`` starts paho's network thread and waits up to ``connect_timeout_s`` for the
    first connection (ConnectionError if none); after that, a lost connection is retried
    with exponential backoff between ``min_backoff_s`` and ``max_backoff_s`` and every
    subscription is renewed on reconnection. Callbacks run in paho's network thread.
    """

    def __init__(
        self,
        url: str,
        *,
        client_id: str | None = None,
        min_backoff_s: float = 0.25,
        max_backoff_s: float = 8.0,
        connect_timeout_s: float = 10.0,
        keepalive_s: int = 10,
        auth: BrokerAuth | None = None,
    ) -> None:
        import paho.mqtt.client as mqtt

        self.url = url
        self.host, self.port = parse_broker_url(url)
        auth = auth or BrokerAuth()
        self.client_id = client_id or f"ariadne-{uuid.uuid4().hex[:10]}"
        self.connect_timeout_s = connect_timeout_s
        self.keepalive_s = keepalive_s
        self._mqtt = mqtt
        self._client = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, client_id=self.client_id,
                                   clean_session=True)
        if auth.username is not None:
            self._client.username_pw_set(
                auth.username, auth.password.reveal() if auth.password is not None else None)
        if url.startswith("mqtts:") or auth.ca_file is not None:
            try:
                self._client.tls_set(
                    ca_certs=str(auth.ca_file) if auth.ca_file else None,
                    certfile=str(auth.cert_file) if auth.cert_file else None,
                    keyfile=str(auth.key_file) if auth.key_file else None)
            except (ssl.SSLError, OSError) as error:  # not PEM, a key that does not fit
                files = ", ".join(str(f) for f in (auth.ca_file, auth.cert_file, auth.key_file)
                                  if f is not None) or "the system's CAs"
                raise UserError(f"{files}: cannot use for TLS ({error})") from None
        #: The broker's answer to the last refused connection (e.g. "Not authorized").
        self.refused: str | None = None
        self._client.reconnect_delay_set(min_delay=min_backoff_s, max_delay=max_backoff_s)
        self._client.max_queued_messages_set(100_000)
        self._client.on_connect = self._on_connect
        self._client.on_disconnect = self._on_disconnect
        self._client.on_message = self._on_message
        self._client.suppress_exceptions = True  # logged by paho; the loop thread lives on
        self._client.on_subscribe = self._on_subscribe
        self._pending: set[int] = set()
        self._acked = threading.Condition()
        self._subs: list[tuple[str, Callback]] = []
        self._lock = threading.Lock()
        self._connected = threading.Event()
        self._started = False
        self.connections = 0
        self.on_reconnect: list[Callable[[], None]] = []

    @property
    def connected(self) -> bool:
        """Whether the client is connected to the broker now."""
        return self._connected.is_set()

    def set_will(self, topic: str, payload: dict[str, Any], *, retain: bool = False) -> None:
        """Set the last will (must be called before :meth:`connect`)."""
        if self._started:
            raise RuntimeError("set the last will before connect()")
        self._client.will_set(topic, json.dumps(payload), qos=1, retain=retain)

    def connect(self) -> None:
        """Connect (asynchronously retried) and wait for the first connection."""
        if not self._started:
            self._started = True
            self._client.connect_async(self.host, self.port, keepalive=self.keepalive_s)
            self._client.loop_start()
        if not self._connected.wait(self.connect_timeout_s):
            if self.refused is not None:
                raise ConnectionError(f"the MQTT broker at {self.url} refused the "
                                      f"connection: {self.refused}")
            raise ConnectionError(f"no MQTT broker answered at {self.url} within "
                                  f"{self.connect_timeout_s:g} s")
        self._wait_acks(self.connect_timeout_s)

    def _wait_acks(self, timeout_s: float) -> None:
        """Wait until the broker has acknowledged every subscription sent so far."""
        if threading.current_thread() is getattr(self._client, "_thread", None):
            return  # inside paho's own thread the acks cannot arrive while we wait
        with self._acked:
            self._acked.wait_for(lambda: not self._pending, timeout_s)

    def _send_subscribe(self, pattern: str) -> None:
        with self._acked:
            rc, mid = self._client.subscribe(pattern, qos=1)
            if rc == self._mqtt.MQTT_ERR_SUCCESS and mid is not None:
                self._pending.add(mid)

    def _on_subscribe(self, client: Any, userdata: Any, mid: int, reason_codes: Any,
                      properties: Any) -> None:
        with self._acked:
            self._pending.discard(mid)
            self._acked.notify_all()

    def wait_connected(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` for the connection; whether it is up."""
        return self._connected.wait(timeout_s)

    def close(self) -> None:
        """Disconnect cleanly (the broker does not publish the last will)."""
        if self._started:
            self._client.disconnect()
            self._client.loop_stop()
            self._started = False
        self._connected.clear()

    def publish(self, topic: str, payload: dict[str, Any], *, retain: bool = False) -> None:
        """Publish with QoS 1 (queued by paho while the connection is down)."""
        self._client.publish(topic, json.dumps(payload), qos=1, retain=retain)

    def publish_raw(self, topic: str, raw: bytes | str) -> None:
        """Publish raw bytes (tests: malformed payloads)."""
        self._client.publish(topic, raw, qos=1)

    def subscribe(self, pattern: str, callback: Callback) -> None:
        """Subscribe with QoS 1 (waits for the broker's acknowledgement when connected);
        renewed on every reconnection."""
        with self._lock:
            self._subs.append((pattern, callback))
        if self.connected:
            self._send_subscribe(pattern)
            self._wait_acks(self.connect_timeout_s)

    # ----------------------------------------------------------------- paho callbacks

    def _on_connect(self, client: Any, userdata: Any, flags: Any, reason_code: Any,
                    properties: Any) -> None:
        if reason_code.is_failure:
            self.refused = str(reason_code)
            log.warning("mqtt_connect_refused", layer="fleet", broker=self.url,
                        reason=self.refused)
            return
        with self._lock:
            patterns = sorted({p for p, _ in self._subs})
        for pattern in patterns:
            self._send_subscribe(pattern)
        self.connections += 1
        self._connected.set()
        log.info("mqtt_connected", layer="fleet", broker=self.url, client=self.client_id,
                 connections=self.connections)
        if self.connections > 1:
            for hook in list(self.on_reconnect):
                try:
                    hook()
                except Exception as error:
                    log.error("callback_failed", layer="fleet", topic="<reconnect>",
                              error=type(error).__name__)

    def _on_disconnect(self, client: Any, userdata: Any, flags: Any, reason_code: Any,
                       properties: Any) -> None:
        self._connected.clear()
        log.info("mqtt_disconnected", layer="fleet", broker=self.url, client=self.client_id,
                 reason=str(reason_code))

    def _on_message(self, client: Any, userdata: Any, message: Any) -> None:
        try:
            topic = message.topic  # paho decodes it: a topic that is not UTF-8 raises
            payload = decode_payload(topic, message.payload)
        except Exception as error:  # whatever a message holds, the bus thread goes on
            log.warning("message_dropped", layer="fleet", reason=type(error).__name__)
            self.dropped += 1
            return
        if payload is None:
            self.dropped += 1
            return
        with self._lock:
            targets = [cb for p, cb in self._subs if topic_matches(p, topic)]
        for callback in targets:
            if not _deliver(callback, topic, payload):
                self.callback_failures += 1


def open_bus(url: str | None, **kwargs: Any) -> MessageBus:
    """``MqttBus(url)`` for an ``mqtt(s)://`` URL, a new :class:`InProcessBus` for
    ``None``."""
    if url is None:
        return InProcessBus()
    return MqttBus(url, **kwargs)


def wait_until(predicate: Callable[[], bool], timeout_s: float, *, poll_s: float = 0.01
               ) -> bool:
    """Poll ``predicate`` until it holds or ``timeout_s`` passes (tools and tests)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(poll_s)
    return predicate()
