"""The fuzzy matcher: matches, degrees, contradictions and the travel-frame correction."""

from __future__ import annotations

import dataclasses
import math

import pytest

from executive.datatypes import Landmark, LandmarkType, Pose
from executive.pluginmanager import load_catalog
from plugins.matchers.fuzzy import FuzzyMatcher


def _shifted(features, dx: float):
    """The features as seen from ``dx`` further along (landmarks move back by dx)."""
    lms = tuple(dataclasses.replace(lm, x_m=lm.x_m - dx) for lm in features.landmarks)
    return dataclasses.replace(features, landmarks=lms, extractor="test")


def test_registered_as_fuzzy() -> None:
    assert load_catalog().get("matcher", "fuzzy") is FuzzyMatcher


def test_identical_features_match_fully_without_correction(vs) -> None:
    _, expected = vs.expected_at(Pose(0.0, -5.0, -math.pi / 2, 0), prefer=0)
    result = FuzzyMatcher().compare([expected], expected)
    assert result.correction.contradictions == 0
    assert result.correction.matches and all(m.degree == 1.0 for m in result.correction.matches)
    assert result.correction.d_along_m == 0.0 and result.correction.d_yaw_rad == 0.0
    assert result.correction.confidence > 0.9


@pytest.mark.parametrize("dx", [-0.3, -0.1, 0.12, 0.28])
def test_along_offset_is_recovered(vs, dx: float) -> None:
    _, expected = vs.expected_at(Pose(0.0, -5.0, -math.pi / 2, 0), prefer=0)
    correction = FuzzyMatcher().match([_shifted(expected, dx)], expected)
    assert correction.d_along_m == pytest.approx(dx, abs=1e-9)
    assert correction.contradictions == 0


def test_heading_and_across_from_the_walls(vs) -> None:
    _, expected = vs.expected_at(Pose(0.0, -5.0, -math.pi / 2, 0), prefer=0)
    observed = dataclasses.replace(expected, wall_orientation_rad=expected.wall_orientation_rad
                                   - 0.01, right_wall_m=expected.right_wall_m + 0.05,
                                   left_wall_m=expected.left_wall_m - 0.05)
    c = FuzzyMatcher().match([observed], expected)
    assert c.d_yaw_rad == pytest.approx(0.01)
    assert c.d_across_m == pytest.approx(0.05)


def test_fuses_front_and_rear_by_median(vs) -> None:
    _, expected = vs.expected_at(Pose(0.0, -5.0, -math.pi / 2, 0), prefer=0)
    a = dataclasses.replace(expected, wall_orientation_rad=-0.02)
    b = dataclasses.replace(expected, wall_orientation_rad=0.0)
    assert FuzzyMatcher().match([a, b], expected).d_yaw_rad == pytest.approx(0.01)


def test_a_door_where_the_map_has_wall_is_a_contradiction(vs) -> None:
    m = vs.corridor_map(1)  # the crossbar: long plain walls
    expected = vs.expected(1, 5.0, 0.0, 0.0)
    assert m.number == 1
    taken = [lm.x_m for lm in expected.landmarks if lm.side == "left"]
    free = [x / 10 for x in range(-40, 40)
            if abs(x / 10) >= 1.3 and all(abs(x / 10 - t) > 1.6 for t in taken)]
    assert free
    ghost = Landmark(LandmarkType.DOOR, free[0], 1.2, 1.0, "left", 0.12)
    observed = dataclasses.replace(expected, landmarks=(*expected.landmarks, ghost))
    assert FuzzyMatcher().match([observed], expected).contradictions == 1


def test_wrong_width_is_a_contradiction_and_corrects_nothing(vs) -> None:
    _, expected = vs.expected_at(Pose(0.0, -5.0, -math.pi / 2, 0), prefer=0)
    observed = dataclasses.replace(expected, width_m=4.0)
    c = FuzzyMatcher().match([observed], expected)
    assert c.contradictions >= 1 and c.confidence == 0.0 and not c.matches


def test_type_confusion_gives_a_partial_degree(vs) -> None:
    _, expected = vs.expected_at(Pose(0.0, -5.0, -math.pi / 2, 0), prefer=0)
    door = next(lm for lm in expected.landmarks
                if lm.type == LandmarkType.DOOR and abs(lm.x_m) >= 1.3)
    as_niche = dataclasses.replace(door, type=LandmarkType.NICHE)
    observed = dataclasses.replace(expected, landmarks=(as_niche,))
    match = FuzzyMatcher().match([observed], expected).matches[0]
    assert match.expected == door and 0.3 <= match.degree < 1.0
