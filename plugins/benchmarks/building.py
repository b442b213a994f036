"""The ``building`` benchmark: parse + validate a large generated building.

A synthetic building of 1,000 corridors and 50,000 wall elements (``quick``: 100 and 5,000)
is written to a temporary folder; a fresh Python process then loads it with
``load_building`` (parse, persons table, validation) and reports the elapsed time and its
peak resident set size. Figures: ``parse_validate_s`` (target < 1 s) and ``peak_rss_mb``
(target < 200 MB, the whole process including the interpreter and numpy).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from typing import ClassVar

import structlog

from executive.hookspecs import hookimpl
from executive.interfaces import Benchmark
from executive.spatialdb import generate_building, write_building

log = structlog.get_logger()

_CHILD = """
import json, resource, sys, time
from executive.spatialdb import load_building
start = time.perf_counter()
building = load_building(sys.argv[1])
elapsed = time.perf_counter() - start
# VmHWM is this process image's own peak; ru_maxrss would include the parent's RSS at fork.
try:
    with open("/proc/self/status") as status:
        peak_kb = next(int(l.split()[1]) for l in status if l.startswith("VmHWM:"))
except (OSError, StopIteration):
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"seconds": elapsed, "peak_kb": peak_kb,
                  "corridors": len(building.corridors)}))
"""


class BuildingBenchmark(Benchmark):
    """Parse and validate a generated building of 1,000 corridors, 50,000 wall elements."""

    name: ClassVar[str] = "building"

    def run(self, *, quick: bool = False) -> dict[str, float]:
        """Return ``parse_validate_s`` and ``peak_rss_mb`` of the load in a fresh process."""
        corridors, elements = (100, 5_000) if quick else (1_000, 50_000)
        bound = log.bind(layer="executive")
        building = generate_building(corridors=corridors, wall_elements=elements, seed=0)
        with tempfile.TemporaryDirectory(prefix="ariadne-bench-") as folder:
            write_building(building, folder)
            result = subprocess.run(
                [sys.executable, "-c", _CHILD, folder],
                capture_output=True, text=True, check=True,
            )
        figures = json.loads(result.stdout.strip().splitlines()[-1])
        out = {
            "parse_validate_s": round(float(figures["seconds"]), 4),
            "peak_rss_mb": round(float(figures["peak_kb"]) / 1024, 1),
        }
        bound.info("benchmark_finished", bench=self.name, corridors=corridors,
                   wall_elements=elements, **out)
        return out


@hookimpl
def register_benchmarks() -> list[type[Benchmark]]:
    """The spatial-database benchmark."""
    return [BuildingBenchmark]
