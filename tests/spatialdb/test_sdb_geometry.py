"""Floor geometry: segment counts, end walls, recessed niches, no codes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from executive.spatialdb import Building, SegmentKind, floor_geometry, parse_text


def _one(text_walls: str, points: str = "0 0 0") -> Building:
    return parse_text("<Corridor>\n1 A 0 200 1000 300 0\n" + points + "\n</Corridor>\n"
                      + text_walls)


def test_flat_wall_and_end_walls() -> None:
    g = floor_geometry(_one("<RightWall>\n1 ffffff 20 0 1000 0 0 0 0 0 0\n</RightWall>\n"), 0)
    assert g.segments.shape == (3, 4)
    assert list(g.kinds) == [SegmentKind.WALL, SegmentKind.END_WALL, SegmentKind.END_WALL]
    np.testing.assert_allclose(g.segments[0], [0, -1, 10, -1], atol=1e-12)
    np.testing.assert_allclose(g.segments[1], [0, -1, 0, 1], atol=1e-12)
    assert g.heights_m[0] == pytest.approx(3.0)  # height 0 = the corridor's


def test_recessed_niche_has_face_and_two_sides() -> None:
    walls = ("<LeftWall>\n1 ffffff 20 0 400 0 0 0 0 0 0\n21 ffffff 20 400 80 30 2 220 0 0 0\n"
             "1 ffffff 20 480 520 0 0 0 0 0 0\n</LeftWall>\n")
    g = floor_geometry(_one(walls), 0)
    niche = g.segments[g.kinds == SegmentKind.NICHE]
    assert len(niche) == 3
    np.testing.assert_allclose(niche[0], [4.0, 1.3, 4.8, 1.3], atol=1e-12)  # recessed face
    np.testing.assert_allclose(niche[1], [4.0, 1.0, 4.0, 1.3], atol=1e-12)


def test_branch_at_an_end_opens_it() -> None:
    g = floor_geometry(_one("", points="0 0 0 1000 0 0"), 0)
    ends = g.segments[g.kinds == SegmentKind.END_WALL]
    assert len(ends) == 1 and ends[0][0] == pytest.approx(0.0)


def test_heading_rotates_the_corridor() -> None:
    b = parse_text("<Corridor>\n1 A 0 200 1000 300 90\n100 200 0\n</Corridor>\n"
                   "<RightWall>\n1 ffffff 20 0 1000 0 0 0 0 0 0\n</RightWall>\n")
    g = floor_geometry(b, 0)
    np.testing.assert_allclose(g.segments[0], [2.0, 2.0, 2.0, 12.0], atol=1e-9)


def test_tiny_level_contents(tiny: Building) -> None:
    g0, g1 = floor_geometry(tiny, 0), floor_geometry(tiny, 1)
    assert g0.corridor_numbers == [1, 2] and g1.corridor_numbers == [3]
    assert g0.elevator_numbers == [9] == g1.elevator_numbers
    assert sorted(g0.office_designators) == ["T-01", "T-02", "T-Kueche", "T-Post"]
    assert len(g0.chargers) == 1 and len(g0.optical_lines) == 2
    x, y, yaw = g0.chargers[0]
    assert yaw == pytest.approx(math.pi / 2)  # on the right wall of an east-bound hall
    assert set(g0.door_numbers[g0.door_numbers >= 0].tolist()) == {1, 2}
    assert not g0.obstacles()[g0.kinds == SegmentKind.LINE].any()
    assert (g0.kinds == SegmentKind.ELEVATOR_CABIN).sum() == 3
    assert len(g0.colours) == len(g0.segments) == len(g0.heights_m)


def test_robobench_geometry(robobench: Building) -> None:
    for level in range(3):
        g = floor_geometry(robobench, level)
        assert len(g.corridor_outlines) == 5 and len(g.elevator_cabins) == 2
        assert (g.kinds == SegmentKind.ELEVATOR_DOOR).sum() == 2
        assert np.isfinite(g.segments).all()
