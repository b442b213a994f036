"""The synthetic-building generator and the ``building`` benchmark (figures, not timing)."""

from __future__ import annotations

import pytest

from executive.spatialdb import (
    building_summary,
    generate_building,
    load_building,
    validate_building,
    write_building,
)


@pytest.mark.parametrize(("corridors", "elements", "levels"), [(3, 40, 3), (50, 2000, 2),
                                                               (120, 3000, 3)])
def test_generated_building_validates(corridors: int, elements: int, levels: int) -> None:
    building = generate_building(corridors=corridors, wall_elements=elements, levels=levels)
    assert validate_building(building) == []
    s = building_summary(building)
    assert s["corridors"] == corridors
    assert s["levels"] == levels
    assert s["elevators"] >= 1
    assert abs(s["wall_elements"] - elements) <= max(20, elements // 50)


def test_write_building_round_trips(tmp_path) -> None:
    building = generate_building(corridors=30, wall_elements=900, seed=3)
    write_building(building, tmp_path)
    loaded = load_building(tmp_path)
    assert loaded == building
    assert len(loaded.persons) == len(building.persons)


def test_generator_is_deterministic() -> None:
    a = generate_building(corridors=20, wall_elements=500, seed=7)
    b = generate_building(corridors=20, wall_elements=500, seed=7)
    assert a == b


def test_building_benchmark_quick_reports_its_figures() -> None:
    from plugins.benchmarks.building import BuildingBenchmark

    figures = BuildingBenchmark().run(quick=True)
    assert set(figures) == {"parse_validate_s", "peak_rss_mb"}
    assert figures["parse_validate_s"] > 0 and figures["peak_rss_mb"] > 0
