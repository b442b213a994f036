"""The virtual sensor: expected features from the spatial database at a pose."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from executive.datatypes import LandmarkType, Pose


def test_corridor_zero_table_holds_its_wall_elements(vs) -> None:
    m = vs.corridor_map(0)
    kinds = {(int(t), round(float(c), 3), int(s)) for t, c, s in
             zip(m.types, m.centres_m, m.sides, strict=True)}
    # fire extinguisher 74-127 cm on the right, niche 1318-1398 cm on the right
    assert (3, 1.005, -1) in kinds
    assert (1, 13.58, -1) in kinds
    # the crossbar opening on the left (992-1198 cm) is a branch
    assert (4, 10.95, 1) in kinds
    # the fire door at 850-950 cm is an end candidate both ways, not a wall landmark
    assert sorted(m.ends_m.tolist()).count(9.0) == 2


def test_expected_features_in_robot_frame(vs) -> None:
    number, features = vs.expected_at(Pose(-0.3, -3.0, -math.pi / 2 + 0.02, 0), prefer=0)
    assert number == 0
    assert math.isclose(features.width_m, 2.06)
    assert math.isclose(features.right_wall_m, 0.73, abs_tol=1e-9)  # lateral -0.3
    assert math.isclose(features.wall_orientation_rad, -0.02, abs_tol=1e-9)
    doors = [lm for lm in features.landmarks if lm.type == LandmarkType.DOOR]
    # the right wall door 434-534 cm lies 1.84 m ahead on the right
    assert any(lm.side == "right" and abs(lm.x_m - 1.84) < 0.05 for lm in doors)
    ends = [lm for lm in features.landmarks if lm.type == LandmarkType.END_OF_CORRIDOR]
    assert any(abs(lm.x_m - 6.0) < 0.05 for lm in ends)  # the fire door leaf at 9 m


def test_driving_back_swaps_sides(vs) -> None:
    _, ahead = vs.expected_at(Pose(0.0, -3.0, -math.pi / 2, 0), prefer=0)
    _, back = vs.expected_at(Pose(0.0, -3.0, math.pi / 2, 0), prefer=0)
    assert math.isclose(ahead.right_wall_m, back.left_wall_m)
    ext_ahead = [lm for lm in ahead.landmarks if lm.type == LandmarkType.FIRE_EXTINGUISHER]
    ext_back = [lm for lm in back.landmarks if lm.type == LandmarkType.FIRE_EXTINGUISHER]
    assert ext_ahead[0].side == "right" and ext_back[0].side == "left"
    assert math.isclose(ext_ahead[0].x_m, -ext_back[0].x_m, abs_tol=1e-9)


@settings(max_examples=50, deadline=None)
@given(along=st.floats(0.5, 21.4), lateral=st.floats(-0.8, 0.8))
def test_locate_round_trips(vs, along: float, lateral: float) -> None:
    m = vs.corridor_map(0)
    x, y = m.to_global(along, lateral)
    number, a, lat = vs.locate(Pose(x, y, 0.0, 0), prefer=0)
    assert number == 0
    assert math.isclose(a, along, abs_tol=1e-9) and math.isclose(lat, lateral, abs_tol=1e-9)
