"""Strict JSON for every machine-readable output: ``--json``, report.json, the event log.

Python's :func:`json.dumps` writes ``NaN``, ``Infinity`` and ``-Infinity`` for non-finite
floats by default, which no strict JSON parser accepts (``jq``, JavaScript's
``JSON.parse``, Go, Rust). Here a non-finite number becomes ``null`` and anything else
non-finite that slips through raises instead of writing invalid JSON.

numpy is not imported here: a numpy scalar can only exist once numpy is loaded, so the
numpy checks run only then (``ariadne --help`` must not pay for numpy).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Mapping
from typing import Any


def finite_or_null(value: Any) -> Any:
    """``value`` with every non-finite float (``nan``, ``inf``) inside it replaced by ``None``.

    Mappings, lists and tuples are walked; numpy scalars become Python numbers.
    """
    if isinstance(value, bool) or value is None or isinstance(value, str | int):
        return value
    np = sys.modules.get("numpy")  # None while numpy is not loaded: no numpy scalar yet
    if isinstance(value, float) or (np is not None and isinstance(value, np.floating)):
        number = float(value)
        return number if math.isfinite(number) else None
    if np is not None and isinstance(value, np.integer):
        return int(value)
    if isinstance(value, Mapping):
        return {key: finite_or_null(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [finite_or_null(item) for item in value]
    return value


def strict_json(value: Any, **options: Any) -> str:
    """``json.dumps(value, **options)`` as strict JSON (non-finite numbers as ``null``)."""
    return json.dumps(finite_or_null(value), allow_nan=False, **options)
