"""The ``features`` benchmark: accuracy and throughput of the layer II extractors.

Runs :func:`plugins.features.harness.run_harness` (synthetic corridors scanned with the
simulated laser, plus the consistency checks on the real CARMEN logs when
``../shared/data/laser/`` is there), prints the full harness table to stderr (so ``--json``
stays one object on stdout) and returns the headline figures:

``roco_scans_per_s``, ``split_merge_scans_per_s`` (single-scan ``extract`` on 361-beam
scans, one core; the best of seven timed runs, ``*_scans_per_s_median`` their median, as the
machine may be shared), ``roco_batch_scans_per_s`` (``extract_batch`` on an ``(M, 361)``
array), ``roco_speedup_vs_split_merge``, and for ``roco`` and ``split_merge`` each:
``*_orientation_mean_deg`` and ``*_orientation_max_deg`` (scans whose y-span exceeds 5 m),
``*_width_median_err_m``, ``*_landmark_recall``, ``*_landmark_precision``, plus
``*_robustness`` (share of corridor scans with a corridor found), ``*_landmark_pos_within_10cm`` and
``*_obstacle_class_accuracy``. The ROCO refinements (core, +iteration, +sub-bin, +fit) are
rows of the printed table.
"""

from __future__ import annotations

import math
import sys
from typing import ClassVar

import structlog

from executive.hookspecs import hookimpl
from executive.interfaces import Benchmark
from plugins.features.harness import format_table, run_harness

log = structlog.get_logger()

_KEYS = (
    "orientation_mean_deg",
    "orientation_max_deg",
    "width_median_err_m",
    "landmark_recall",
    "landmark_precision",
    "robustness",
    "landmark_pos_within_10cm",
    "obstacle_class_accuracy",
)


class FeaturesBenchmark(Benchmark):
    """ROCO vs split-and-merge: orientation, width, landmarks, obstacles, throughput."""

    name: ClassVar[str] = "features"

    def run(self, *, quick: bool = False) -> dict[str, float]:
        """Run the harness; print its table to stderr; return the figures."""
        results = run_harness(quick=quick)
        print(format_table(results), file=sys.stderr)
        figures: dict[str, float] = {}
        for variant in ("roco", "split_merge"):
            summary = results["variants"][variant]
            figures[f"{variant}_scans_per_s"] = round(summary["scans_per_s"], 1)
            figures[f"{variant}_scans_per_s_median"] = round(summary["scans_per_s_median"], 1)
            for key in _KEYS:
                value = summary[key]
                figures[f"{variant}_{key}"] = round(value, 5) if math.isfinite(value) else value
        roco = results["variants"]["roco"]
        figures["roco_batch_scans_per_s"] = round(roco["batch_scans_per_s"], 1)
        figures["roco_batch_scans_per_s_median"] = round(roco["batch_scans_per_s_median"], 1)
        figures["roco_speedup_vs_split_merge"] = round(
            roco["scans_per_s"] / results["variants"]["split_merge"]["scans_per_s"], 1)
        for variant in ("roco_core", "roco_iterate", "roco_iterate_subbin"):
            summary = results["variants"][variant]
            figures[f"{variant}_orientation_mean_deg"] = round(summary["orientation_mean_deg"], 5)
            figures[f"{variant}_scans_per_s"] = round(summary["scans_per_s"], 1)
        log.info("features_benchmark_done", layer="II", cases=results["cases"])
        return figures


@hookimpl
def register_benchmarks() -> list[type[Benchmark]]:
    """The features benchmark."""
    return [FeaturesBenchmark]
