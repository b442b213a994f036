"""Entry point of the ``ariadne`` command (filled in by the lead)."""

from __future__ import annotations


def main() -> None:
    """Run the command line."""
    raise SystemExit("ariadne: the command line is being assembled")
