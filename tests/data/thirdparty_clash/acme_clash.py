"""A second third-party plugin that claims a name acme-ariadne already uses (test fixture)."""

from __future__ import annotations

from acme_ariadne import AcmeOutlineExporter

from executive.hookspecs import hookimpl


class ClashingExporter(AcmeOutlineExporter):
    """Claims the exporter name ``acme_outline`` a second time."""

    name = "acme_outline"


@hookimpl
def register_exporters():
    return [ClashingExporter]
