"""The split-and-merge peer: lines, corridor features, robustness."""

from __future__ import annotations

import math

import numpy as np
import pytest
from feature_scenes import angle_error_deg, corridor_segments, points_scan, scan_of
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from executive.datatypes import Features, LandmarkType, Pose
from executive.errors import ConfigError
from plugins.features.split_merge import SplitMergeExtractor, SplitMergeOptions, extract_lines


def test_lines_of_a_square_room_have_their_corners_as_end_points():
    t = np.linspace(0.0, 1.0, 50, endpoint=False)
    # Three sides of a 4 m square, in scan order: right side, far side, left side.
    x = np.concatenate([t * 4.0, np.full(50, 4.0), 4.0 - t * 4.0])
    y = np.concatenate([np.full(50, -2.0), -2.0 + t * 4.0, np.full(50, 2.0)])
    lines = extract_lines(x, y, SplitMergeOptions())
    assert len(lines) == 3
    far = lines[1]
    assert far.x0_m == pytest.approx(4.0, abs=0.01) and far.x1_m == pytest.approx(4.0, abs=0.01)
    assert far.rms_m < 1e-9
    assert all(line.points >= 45 for line in lines)


@pytest.mark.parametrize("yaw_deg", [0.0, 25.0, -40.0])
def test_corridor_features_from_lines(yaw_deg):
    yaw = math.radians(yaw_deg)
    f = SplitMergeExtractor().extract(scan_of(corridor_segments(2.2), Pose(0.0, -0.3, yaw),
                                              noise_std_m=0.01, seed=2))
    assert f.corridor, f.reason
    assert f.extractor == "split_merge"
    assert f.width_m == pytest.approx(2.2, abs=0.03)
    assert angle_error_deg(f.wall_orientation_rad, -yaw) < 0.5
    assert f.robot_orientation_rad == pytest.approx(-f.wall_orientation_rad)
    assert len(f.lines) >= 2


def test_end_of_corridor_from_a_perpendicular_line():
    f = SplitMergeExtractor().extract(scan_of(corridor_segments(2.0, length_m=7.0, end_wall=True),
                                              Pose(0.0, 0.0, 0.0), noise_std_m=0.01))
    ends = [lm for lm in f.landmarks if lm.type is LandmarkType.END_OF_CORRIDOR]
    assert len(ends) == 1
    assert ends[0].x_m == pytest.approx(7.0, abs=0.1)


def test_degenerate_input_and_perpendicular_walls():
    empty = SplitMergeExtractor().extract(points_scan(np.zeros(0), np.zeros(0)))
    assert empty.reason == "empty scan"
    f = SplitMergeExtractor().extract(scan_of(corridor_segments(2.0, start_m=-20, length_m=20),
                                              Pose(0.0, 0.0, math.radians(80))))
    assert not f.corridor and f.reason


@settings(max_examples=100, deadline=None)
@given(data=hnp.arrays(np.float64, st.integers(0, 300),
                       elements=st.floats(allow_nan=True, allow_infinity=True, width=64)))
def test_property_never_raises_on_random_arrays(data):
    half = len(data) // 2
    f = SplitMergeExtractor().extract_xy(data[:half], data[half : 2 * half])
    assert isinstance(f, Features)
    assert f.corridor or f.reason


def test_unknown_option_is_a_config_error():
    with pytest.raises(ConfigError, match="unknown split_merge option"):
        SplitMergeExtractor(gaps=1)


def test_registered_through_its_entry_point():
    from importlib.metadata import entry_points

    from executive.pluginmanager import make_catalog

    eps = {ep.name: ep.value for ep in entry_points(group="ariadne")}
    assert eps["split_merge"] == "plugins.features.split_merge"
    assert eps["features_bench"] == "plugins.benchmarks.features"
    catalog = make_catalog([("split_merge", "plugins.features.split_merge"),
                            ("features_bench", "plugins.benchmarks.features")],
                           load_entry_points=False)
    assert catalog.get("feature_extractor", "split_merge") is SplitMergeExtractor
    assert catalog.get("benchmark", "features").name == "features"
