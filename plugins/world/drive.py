"""The simulated differential-drive base: true pose, limits and noisy wheel encoders.

The robot is 0.8 x 0.6 m, drives at most 0.8 m/s and carries at most 200 kg. A
:class:`~executive.datatypes.MotionCommand` sent to :class:`SimulatedDiffDrive` is clamped
to the limits (and to 0 when the base is stopped: battery empty, robot dead) and integrated
by :meth:`SimulatedDiffDrive.integrate` into the *true* pose (exact unicycle arcs). The wheel
encoders see each wheel's distance scaled by a per-wheel calibration error drawn once from
the robot's RNG, plus a small per-step noise: about 5 cm along 30 m (the paper's figure);
the odometry pose is dead-reckoned from them.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from executive.datatypes import MotionCommand, Pose
from executive.hookspecs import hookimpl
from executive.interfaces import Drive
from executive.localization.odometry import arc
from plugins.sensors.simulated_laser import Box

LENGTH_M = 0.8
WIDTH_M = 0.6
MAX_SPEED_MPS = 0.8
MAX_OMEGA_RADPS = 1.2
PAYLOAD_LIMIT_KG = 200.0
WHEEL_BASE_M = 0.5


class SimulatedDiffDrive(Drive):
    """Simulated differential drive with noisy encoders; the simulator owns the true pose."""

    name: ClassVar[str] = "sim_diff_drive"

    def __init__(
        self,
        *,
        pose: Pose | None = None,
        rng: np.random.Generator | None = None,
        scale_error_std: float = 0.0017,
        differential_error_std: float = 0.00002,
        step_noise_std: float = 0.0001,
        max_speed_mps: float = MAX_SPEED_MPS,
        max_omega_radps: float = MAX_OMEGA_RADPS,
    ) -> None:
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.pose = pose or Pose()
        self.odometry = self.pose
        self.max_speed_mps = max_speed_mps
        self.max_omega_radps = max_omega_radps
        common = float(self.rng.normal(0.0, scale_error_std))
        diff = float(self.rng.normal(0.0, differential_error_std))
        self.left_scale = 1.0 + common - diff
        self.right_scale = 1.0 + common + diff
        self.step_noise_std = step_noise_std
        self.command = MotionCommand(0.0, 0.0)
        self.stopped = False
        self.distance_m = 0.0
        self.encoder_left_m = 0.0
        self.encoder_right_m = 0.0

    def send(self, command: MotionCommand) -> None:
        """Take ``command`` (clamped to the speed and turn limits) for the next steps."""
        v = min(max(command.v_mps, -self.max_speed_mps), self.max_speed_mps)
        w = min(max(command.omega_radps, -self.max_omega_radps), self.max_omega_radps)
        self.command = MotionCommand(v, w, command.stamp_s, command.mode)

    def stop(self) -> None:
        """Cut the motors (battery empty, robot dead): commands are ignored."""
        self.stopped = True
        self.command = MotionCommand(0.0, 0.0)

    def place(self, pose: Pose, *, reset_odometry: bool = False) -> None:
        """Move the true pose (elevator floor change, docking fixture)."""
        self.pose = pose
        if reset_odometry:
            self.odometry = pose
        else:
            self.odometry = Pose(self.odometry.x_m, self.odometry.y_m, self.odometry.yaw_rad,
                                 pose.floor)

    def snapshot(self) -> tuple[Pose, Pose, float, float, float]:
        """What :meth:`integrate` changes: true pose, odometry, encoders, distance."""
        return (self.pose, self.odometry, self.encoder_left_m, self.encoder_right_m,
                self.distance_m)

    def restore(self, saved: tuple[Pose, Pose, float, float, float]) -> None:
        """Undo the steps since :meth:`snapshot`: the base stalled against a wall (the motor
        controller's stall detection holds the wheels, so the encoders do not count)."""
        (self.pose, self.odometry, self.encoder_left_m, self.encoder_right_m,
         self.distance_m) = saved

    def footprint(self) -> Box:
        """The robot's body at its true pose, as the other robots' lasers see it."""
        p = self.pose
        return Box(p.x_m, p.y_m, length_m=LENGTH_M, width_m=WIDTH_M, yaw_rad=p.yaw_rad)

    @property
    def moving(self) -> bool:
        """The base is commanded to move."""
        return not self.stopped and (self.command.v_mps != 0.0 or self.command.omega_radps != 0.0)

    def integrate(self, dt_s: float) -> None:
        """Move the true pose by the command over ``dt_s`` and update the encoders."""
        if self.stopped or dt_s <= 0.0:
            return
        v, w = self.command.v_mps, self.command.omega_radps
        if v == 0.0 and w == 0.0:
            return
        d, dyaw = v * dt_s, w * dt_s
        self.pose = arc(self.pose, d, dyaw)
        self.distance_m += abs(d)
        half = WHEEL_BASE_M / 2.0
        left, right = d - dyaw * half, d + dyaw * half
        noise = self.rng.normal(0.0, self.step_noise_std, 2) * math.sqrt(abs(d) + abs(dyaw) * half)
        left_seen = left * self.left_scale + float(noise[0])
        right_seen = right * self.right_scale + float(noise[1])
        self.encoder_left_m += left_seen
        self.encoder_right_m += right_seen
        self.odometry = arc(self.odometry, (left_seen + right_seen) / 2.0,
                             (right_seen - left_seen) / WHEEL_BASE_M)


@hookimpl
def register_drives() -> list[type[Drive]]:
    """The simulated differential-drive base."""
    return [SimulatedDiffDrive]
