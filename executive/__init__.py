"""Ariadne: a mission executive on the five-layer sensor architecture.

The ``executive`` package holds the architecture itself (hook specifications, the plugin
manager and registries, the layer data types, errors, logging, the spatial database and the
command line). Sensor-, algorithm- and device-specific code lives in ``plugins`` and is found
only through the ``ariadne`` entry-point group.

``__version__`` is the installed distribution's version, looked up on first use: reading the
package metadata costs more than the rest of ``ariadne --help``.
"""

from __future__ import annotations

from typing import Any


def __getattr__(name: str) -> Any:
    """``__version__`` on first access (``0.0.0+unknown`` in a source tree not installed)."""
    if name != "__version__":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        found = version("ariadne-executive")
    except PackageNotFoundError:  # running from a source tree that is not installed
        found = "0.0.0+unknown"
    globals()["__version__"] = found
    return found
