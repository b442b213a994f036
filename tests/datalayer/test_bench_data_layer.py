"""The data-layer benchmark runs the real code path and reports its figure keys."""

from __future__ import annotations

import math

from executive.pluginmanager import load_catalog
from plugins.benchmarks.data_layer import DataLayerBenchmark, benchmark_zones, corridor_ranges

KEYS = {"data_layer_scans_per_s", "data_layer_batch_scans_per_s",
        "sick_decode_telegrams_per_s", "sim_laser_scans_per_s"}


def test_quick_run_reports_the_contract_keys() -> None:
    figures = DataLayerBenchmark().run(quick=True)
    assert set(figures) == KEYS
    assert all(isinstance(v, float) and math.isfinite(v) and v > 0 for v in figures.values())


def test_registered_as_data_layer() -> None:
    assert load_catalog().get("benchmark", "data-layer") is DataLayerBenchmark


def test_benchmark_scene_exercises_every_verdict() -> None:
    from executive.datalayer import DataLayer

    ranges, angles = corridor_ranges(400)
    batch = DataLayer(zones=benchmark_zones(), speed_mps=0.4).process_batch(ranges, angles)
    assert set(batch.state.tolist()) == {0, 1, 2}
    assert len(benchmark_zones()) == 3
