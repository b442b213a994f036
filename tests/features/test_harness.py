"""The accuracy harness and the ``features`` benchmark (no wall-clock assertions)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from executive.datatypes import LandmarkType
from plugins.benchmarks.features import FeaturesBenchmark
from plugins.features.harness import evaluate, format_table, make_cases, real_log_checks
from plugins.features.roco import RocoExtractor
from plugins.features.split_merge import SplitMergeExtractor

CONTRACT = (
    "roco_scans_per_s", "split_merge_scans_per_s", "roco_orientation_mean_deg",
    "roco_orientation_max_deg", "roco_width_median_err_m", "roco_landmark_recall",
    "roco_landmark_precision", "split_merge_orientation_mean_deg",
    "split_merge_orientation_max_deg", "split_merge_width_median_err_m",
    "split_merge_landmark_recall", "split_merge_landmark_precision",
)


@pytest.fixture(scope="module")
def cases():
    return make_cases(36, seed=3)


def test_cases_carry_visible_ground_truth(cases):
    groups = {c.group for c in cases}
    assert groups == {"straight", "landmarks", "person", "robot", "end", "curved"}
    seen = [t for c in cases for t in c.landmarks]
    assert any(t.type is LandmarkType.END_OF_CORRIDOR for t in seen)
    assert all(abs(c.wall_rad) <= math.pi / 4 + 1e-9 for c in cases)
    assert any(c.obstacles for c in cases)


def test_roco_is_accurate_on_the_synthetic_set(cases):
    st = evaluate(RocoExtractor(), cases)
    assert st.found / st.total > 0.95
    errs = [e for _, e in st.orient]
    assert max(errs) < 1.0
    assert sorted(st.width)[len(st.width) // 2] < 0.02
    assert st.tp > 0 and st.tp / (st.tp + st.fn) > 0.8


def test_split_merge_is_evaluated_on_the_same_cases(cases):
    st = evaluate(SplitMergeExtractor(), cases)
    assert st.total == len(cases)
    assert st.found > 0


def test_real_log_checks_skip_cleanly_without_the_folder(tmp_path):
    result = real_log_checks(RocoExtractor, folder=tmp_path / "absent")
    assert isinstance(result, str) and result.startswith("skipped")


def test_real_logs_are_consistent_with_the_slam_poses(shared_dir):
    result = real_log_checks(RocoExtractor, limit=60, folder=shared_dir / "data" / "laser")
    if isinstance(result, str):
        pytest.skip(result)
    assert set(result) == {"intel", "freiburg", "csail"}
    for figures in result.values():
        assert figures["scans"] == 60
        if figures["corridor_rate"] > 0.2:
            assert figures["axis_dev_median_deg"] < 5.0


@pytest.mark.slow
def test_quick_benchmark_reports_the_contract_keys(capsys):
    figures = FeaturesBenchmark().run(quick=True)
    for key in CONTRACT:
        assert key in figures
    assert figures["roco_scans_per_s"] > 0
    table = capsys.readouterr().err
    assert "orientation_mean_deg_span_5_inf" in table
    assert "roco_core" in table


def test_format_table_lists_every_variant(cases):
    from plugins.features.harness import _summary

    results = {"cases": 1, "variants": {"roco": _summary(evaluate(RocoExtractor(), cases[:6]))},
               "real": {"roco": "skipped: test"}}
    text = format_table(results)
    assert "landmark_recall" in text and "skipped: test" in text


def test_a_landmark_cut_off_by_the_field_of_view_is_not_counted():
    from executive.datatypes import Pose
    from plugins.features.harness import TruthLandmark, _in_sight
    from plugins.sensors.simulated_laser import SimulatedLaserSensor

    h = 1.0
    segs = np.array([
        [-5, -h, 0.0, -h], [0.0, -h, 0.0, -h + 0.25], [0.0, -h + 0.25, 0.6, -h + 0.25],
        [0.6, -h + 0.25, 0.6, -h], [0.6, -h, 20, -h], [-5, h, 20, h],
    ])
    sensor = SimulatedLaserSensor(segments=segs)
    bump = TruthLandmark(LandmarkType.PROTRUSION, "right", 0.3, -h, (2,))
    assert _in_sight(bump, sensor, Pose(-3.0, 0.0, 0.0), segs)  # all of it ahead
    assert not _in_sight(bump, sensor, Pose(0.3, 0.0, 0.0), segs)  # half behind the robot
