"""structlog configured once for every layer.

Console output is readable (key=value, coloured on a terminal); ``--log-json FILE`` adds JSON
lines to a file. Every layer logs with a bound ``layer=`` (``"I"`` .. ``"V"``, ``"executive"``)
and, where there is one, ``robot=``. Never log a whole scan or a door/elevator code.

structlog is imported by :func:`configure_logging`, not with this module: importing it costs
more than the rest of ``ariadne --help``.
"""

from __future__ import annotations

import sys
from collections.abc import MutableMapping
from pathlib import Path
from typing import Any, TextIO

from executive.jsonout import strict_json

_json_file: TextIO | None = None


class _Tee:
    """Renders each event to the console and, when configured, as a JSON line to a file."""

    def __init__(self, console: Any, stream: TextIO) -> None:
        self._console = console
        self._stream = stream

    def __call__(self, logger: Any, method_name: str, event_dict: MutableMapping[str, Any]) -> Any:
        if _json_file is not None:
            _json_file.write(strict_json(event_dict, default=str, ensure_ascii=False) + "\n")
            _json_file.flush()
        return self._console(logger, method_name, dict(event_dict))


def configure_logging(
    *, level: str = "warning", json_path: str | Path | None = None, stream: TextIO | None = None
) -> None:
    """Configure structlog for the process (idempotent; the last call wins).

    ``level`` filters console and file alike (``debug``, ``info``, ``warning``, ``error``);
    ``json_path`` appends JSON lines to that file; ``stream`` is the console (stderr by
    default).
    """
    global _json_file
    import logging

    import structlog

    if _json_file is not None:
        _json_file.close()
        _json_file = None
    if json_path is not None:
        path = Path(json_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        _json_file = path.open("a", encoding="utf-8")
    out = stream or sys.stderr
    console = structlog.dev.ConsoleRenderer(colors=out.isatty())
    structlog.configure(
        processors=[
            structlog.contextvars.merge_contextvars,
            structlog.processors.add_log_level,
            structlog.processors.TimeStamper(fmt="iso", utc=True),
            _Tee(console, out),
        ],
        wrapper_class=structlog.make_filtering_bound_logger(
            logging.getLevelNamesMapping()[level.upper()]
        ),
        logger_factory=structlog.PrintLoggerFactory(file=out),
        cache_logger_on_first_use=False,
    )


def close_logging() -> None:
    """Flush and close the JSON log file, if any."""
    global _json_file
    if _json_file is not None:
        _json_file.close()
        _json_file = None
