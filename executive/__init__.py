"""Ariadne: a mission executive on the five-layer sensor architecture.

The ``executive`` package holds the architecture itself (hook specifications, the plugin
manager and registries, the layer data types, errors, logging, the spatial database and the
command line). Sensor-, algorithm- and device-specific code lives in ``plugins`` and is found
only through the ``ariadne`` entry-point group.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("ariadne-executive")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"
