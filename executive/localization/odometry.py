"""Dead reckoning between corrections, and a wheel-encoder model for simulated rides.

:class:`DeadReckoning` carries the estimated pose forward by the *increments* of the
odometry pose (the encoders' own dead-reckoned pose, whatever frame it lives in): the
estimate moves as the robot says it moved, and a correction (layer III) moves only the
estimate, never the odometry. It also counts the driven distance, which paces corrections.

:class:`EncoderModel` turns a true motion (distance, turn) into what two wheel encoders
report: a per-wheel calibration error drawn once (the common part gives the paper's
about 5 cm along 30 m, the differential part a slow heading drift) and a small noise per
step. Benchmarks and tests use it to make odometry for scripted rides.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from executive.datatypes import Pose, wrap_angle


def relative(a: Pose, b: Pose) -> Pose:
    """``a⁻¹ ⊕ b``: pose ``b`` expressed in the frame of pose ``a``."""
    c, s = math.cos(a.yaw_rad), math.sin(a.yaw_rad)
    dx, dy = b.x_m - a.x_m, b.y_m - a.y_m
    return Pose(c * dx + s * dy, -s * dx + c * dy, wrap_angle(b.yaw_rad - a.yaw_rad), b.floor)


def arc(pose: Pose, distance_m: float, dyaw_rad: float) -> Pose:
    """The pose after driving ``distance_m`` while turning by ``dyaw_rad`` (exact arc)."""
    if abs(dyaw_rad) < 1e-9:
        dx, dy = distance_m, 0.0
    else:
        r = distance_m / dyaw_rad
        dx, dy = r * math.sin(dyaw_rad), r * (1.0 - math.cos(dyaw_rad))
    c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
    return Pose(pose.x_m + c * dx - s * dy, pose.y_m + s * dx + c * dy,
                wrap_angle(pose.yaw_rad + dyaw_rad), pose.floor)


class DeadReckoning:
    """The estimated pose, moved by odometry increments; ``driven_m`` counts the distance."""

    def __init__(self, pose: Pose | None = None) -> None:
        self.pose = pose or Pose()
        self.driven_m = 0.0
        self._last: Pose | None = None

    def reset(self, pose: Pose, odometry: Pose | None = None) -> None:
        """Put the estimate at ``pose``; ``odometry`` is the odometry reading at that moment."""
        self.pose = pose
        self._last = odometry

    def update(self, odometry: Pose) -> Pose:
        """Move the estimate by the odometry increment since the previous reading."""
        last, self._last = self._last, odometry
        if last is None:
            return self.pose
        step = relative(last, odometry)
        self.driven_m += math.hypot(step.x_m, step.y_m)
        moved = self.pose.compose(step)
        self.pose = Pose(moved.x_m, moved.y_m, moved.yaw_rad, odometry.floor)
        return self.pose

    def correct(self, pose: Pose) -> None:
        """Replace the estimate (a layer III correction); the odometry reference stays."""
        self.pose = pose


@dataclass
class EncoderModel:
    """Two wheel encoders with calibration errors; integrates the odometry pose.

    ``scale_error_std`` is the spread of the common scale error (0.0017: about 5 cm along
    30 m), ``differential_error_std`` of the left/right difference (heading drift),
    ``step_noise_std`` the noise per step in metres per square root of metre driven.
    """

    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    scale_error_std: float = 0.0017
    differential_error_std: float = 0.00002
    step_noise_std: float = 0.0001
    wheel_base_m: float = 0.5
    pose: Pose = field(default_factory=Pose)

    def __post_init__(self) -> None:
        common = float(self.rng.normal(0.0, self.scale_error_std))
        diff = float(self.rng.normal(0.0, self.differential_error_std))
        self.left_scale = 1.0 + common - diff
        self.right_scale = 1.0 + common + diff

    def drive(self, distance_m: float, dyaw_rad: float) -> Pose:
        """Integrate one true motion step as the encoders see it; return the odometry pose."""
        half = self.wheel_base_m / 2.0
        left, right = distance_m - dyaw_rad * half, distance_m + dyaw_rad * half
        noise = self.rng.normal(0.0, self.step_noise_std, 2) * math.sqrt(
            abs(distance_m) + abs(dyaw_rad) * half)
        left_seen = left * self.left_scale + float(noise[0])
        right_seen = right * self.right_scale + float(noise[1])
        self.pose = arc(self.pose, 0.5 * (left_seen + right_seen),
                        (right_seen - left_seen) / self.wheel_base_m)
        return self.pose

    def place(self, floor: int) -> None:
        """Change floor (an elevator ride) without moving the odometry pose."""
        self.pose = Pose(self.pose.x_m, self.pose.y_m, self.pose.yaw_rad, floor)
