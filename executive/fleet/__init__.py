"""The fleet over the network: VDA 5050 messages, message buses, the job store, the server.

Modules:

* :mod:`executive.fleet.vda5050` — VDA 5050 2.1.0 builders, strict parsers and topics;
* :mod:`executive.fleet.bus` — :class:`MessageBus` with the in-process and MQTT transports;
* :mod:`executive.fleet.jobstore` — jobs in SQLite (WAL), history, idempotency keys;
* :mod:`executive.fleet.dispatch` — the mission server's fleet state and dispatcher;
* :mod:`executive.fleet.vdarobot` — a kinematic VDA 5050 robot (load tests, embedded fleet);
* :mod:`executive.fleet.api` / :mod:`executive.fleet.server` — the HTTP API, web pages, SSE;
* :mod:`executive.fleet.schedules` — the wall-clock runner of ``missions/schedules/``.
"""

from __future__ import annotations
