"""Synthetic corridor scenes for the feature-extractor tests (simulated laser + data layer)."""

from __future__ import annotations

import math

import numpy as np

from executive.datatypes import Pose, ProcessedScan
from plugins.features.corridor import processed_from_scan
from plugins.sensors.simulated_laser import SimulatedLaserSensor


def corridor_segments(width_m: float, *, length_m: float = 40.0, start_m: float = -5.0,
                      end_wall: bool = False) -> np.ndarray:
    """Two straight walls along +x at y = +-width/2 (optionally closed at ``length_m``)."""
    h = width_m / 2.0
    segs = [[start_m, h, length_m, h], [start_m, -h, length_m, -h]]
    if end_wall:
        segs.append([length_m, -h, length_m, h])
    return np.array(segs)


def scan_of(segments: np.ndarray, pose: Pose, *, noise_std_m: float = 0.0, seed: int = 0,
            dynamic: tuple = (), dropout_prob: float = 0.0) -> ProcessedScan:
    """One 361-beam scan of ``segments`` from ``pose``, processed by layer I."""
    sensor = SimulatedLaserSensor(segments=segments, noise_std_m=noise_std_m, seed=seed,
                                  dropout_prob=dropout_prob)
    return processed_from_scan(sensor.scan_at(pose, 0.0, dynamic=dynamic))


def points_scan(x: np.ndarray, y: np.ndarray) -> ProcessedScan:
    """A ProcessedScan carrying arbitrary robot-frame points (for robustness tests)."""
    from executive.datatypes import Scan

    n = len(x)
    r = np.hypot(x, y)
    a = np.arctan2(y, x) if n else np.zeros(0)
    scan = Scan(stamp_s=0.0, ranges_m=r, angles_rad=a, max_range_m=30.0)
    processed = processed_from_scan(scan)
    return ProcessedScan(scan=scan, x_m=x, y_m=y, verdict=processed.verdict)


def angle_error_deg(a_rad: float, b_rad: float) -> float:
    """Smallest difference of two undirected line angles, degrees."""
    return abs(math.degrees(math.remainder(a_rad - b_rad, math.pi)))
