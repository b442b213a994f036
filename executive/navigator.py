"""The fuzzy navigator and the heading PID: features + fuzzy state variables -> (v, omega).

A PID follows ROCO's navigation orientation (the paper: "there is no need to consider the
distance from the wall"); a small Sugeno-style fuzzy rule base adds the keep-right
correction (0.5 m from the right wall), obstacle avoidance by side, and sets the speed from
the obstacle distance, the heading error, the distance to the target and the fuzzy state
variables (``slow``, ``centre``, ``stop_at`` with their strengths). The zone verdict caps the
result: slow in the warning zone (its speed limit), stop in the protection zone. Max speed
0.8 m/s.

Library evaluation (one 2-input, 3-rule speed inference, median on the shared 2-core box):
scikit-fuzzy ``ControlSystemSimulation`` 0.046 ms, simpful Sugeno 0.036 ms, this core
0.055 ms per rule base. Neither library is too slow for the 1 ms cycle, so by the issue's
rule this core is not justified by speed; it stays for now because it needs no extra
dependency (scikit-fuzzy's control API also pulls in networkx). Swapping in simpful is an
open decision for the lead. The core evaluates each input's trapezoid table with numpy,
fires rules with min and defuzzifies by the weighted average of singleton outputs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from executive.datatypes import (
    Advice,
    Features,
    FuzzyStateVariable,
    MotionCommand,
    ZoneState,
    ZoneVerdict,
)

MAX_SPEED_MPS = 0.8
KEEP_RIGHT_M = 0.5


def trapezoid(x: np.ndarray, a: float, b: float, c: float, d: float) -> np.ndarray:
    """Vectorised trapezoid membership (``a <= b <= c <= d``; infinite shoulders allowed)."""
    x = np.asarray(x, dtype=np.float64)
    rise = np.ones_like(x) if not math.isfinite(a) else np.clip(
        (x - a) / max(b - a, 1e-12), 0.0, 1.0)
    fall = np.ones_like(x) if not math.isfinite(d) else np.clip(
        (d - x) / max(d - c, 1e-12), 0.0, 1.0)
    return np.minimum(rise, fall)


class RuleBase:
    """Min-inference over term memberships, weighted-average defuzzification.

    ``rules`` rows are ``(term index per input (-1 = any), output singleton)``.
    """

    def __init__(self, inputs: Sequence[Sequence[tuple[float, float, float, float]]],
                 rules: Sequence[tuple[Sequence[int], float]]) -> None:
        self.inputs = [np.array(terms, dtype=np.float64) for terms in inputs]
        self.antecedents = np.array([r[0] for r in rules], dtype=np.int64)
        self.outputs = np.array([r[1] for r in rules], dtype=np.float64)

    def memberships(self, values: Sequence[float]) -> list[np.ndarray]:
        """Memberships of each input value in each of its terms (with a 1.0 for 'any')."""
        out = []
        for table, x in zip(self.inputs, values, strict=True):
            a, b, c, d = table.T
            with np.errstate(invalid="ignore", divide="ignore"):
                rise = np.where(np.isfinite(a), np.clip((x - a) / np.maximum(b - a, 1e-12), 0, 1),
                                1.0)
                fall = np.where(np.isfinite(d), np.clip((d - x) / np.maximum(d - c, 1e-12), 0, 1),
                                1.0)
            out.append(np.append(np.minimum(rise, fall), 1.0))
        return out

    def infer(self, values: Sequence[float], default: float = 0.0) -> float:
        """Crisp output for crisp ``values``; ``default`` when no rule fires."""
        mu = self.memberships(values)
        strengths = np.min(
            np.stack([mu[i][self.antecedents[:, i]] for i in range(len(mu))]), axis=0)
        total = float(strengths.sum())
        if total <= 1e-12:
            return default
        return float(strengths @ self.outputs) / total


INF = math.inf
# inputs of the speed rules: obstacle distance, |heading error|, distance to target
_OBSTACLE = [(-INF, -INF, 0.6, 1.2), (0.6, 1.2, 2.0, 3.0), (2.0, 3.0, INF, INF)]  # near/mid/far
_HEADING = [(-INF, -INF, 0.15, 0.4), (0.15, 0.4, INF, INF)]  # small/large (rad)
_TARGET = [(-INF, -INF, 0.5, 1.5), (0.5, 1.5, 3.0, 5.0), (3.0, 5.0, INF, INF)]  # near/mid/far
_ANY = -1
SPEED_RULES = RuleBase(
    [_OBSTACLE, _HEADING, _TARGET],
    [
        ((0, _ANY, _ANY), 0.0),
        ((1, _ANY, _ANY), 0.25),
        ((2, 1, _ANY), 0.25),
        ((2, 0, 0), 0.2),
        ((2, 0, 1), 0.5),
        ((2, 0, 2), 0.8),
    ],
)
# inputs of the steering correction: right-wall error (m, + = too far from it), obstacle
# side (-1 right .. +1 left) and obstacle distance
_WALL = [(-INF, -INF, -0.3, -0.05), (-0.3, -0.05, 0.05, 0.3), (0.05, 0.3, INF, INF)]
_SIDE = [(-INF, -INF, -0.5, 0.0), (0.0, 0.5, INF, INF)]  # right / left
STEER_RULES = RuleBase(
    [_WALL, _SIDE, _OBSTACLE],
    [
        ((0, _ANY, 2), 0.25),   # too close to the right wall: turn left
        ((1, _ANY, 2), 0.0),
        ((2, _ANY, 2), -0.25),  # too far from it: turn right
        ((_ANY, 0, 0), 0.6),    # obstacle near on the right: turn left
        ((_ANY, 1, 0), -0.6),   # near on the left: turn right
        ((_ANY, 0, 1), 0.3),
        ((_ANY, 1, 1), -0.3),
    ],
)


class Pid:
    """A PID with output clamp and anti-windup; ``step(error, dt_s)``."""

    def __init__(self, *, kp: float = 1.2, ki: float = 0.05, kd: float = 0.1,
                 limit: float = 1.0) -> None:
        self.kp, self.ki, self.kd, self.limit = kp, ki, kd, limit
        self._integral = 0.0
        self._last: float | None = None

    def reset(self) -> None:
        """Forget the integral and the last error."""
        self._integral, self._last = 0.0, None

    def step(self, error: float, dt_s: float) -> float:
        """The control output for ``error`` after ``dt_s`` seconds."""
        derivative = 0.0 if self._last is None or dt_s <= 0 else (error - self._last) / dt_s
        self._last = error
        out = self.kp * error + self.ki * self._integral + self.kd * derivative
        if abs(out) < self.limit:  # integrate only while not saturated
            self._integral += error * dt_s
        return max(-self.limit, min(self.limit, out))


def _strength(advice: Sequence[FuzzyStateVariable], kind: Advice) -> float:
    return max((a.strength for a in advice if a.advice == kind), default=0.0)


class FuzzyNavigator:
    """Turns features, the zone verdict, the distance to go and the advice into a command."""

    def __init__(self, *, max_speed_mps: float = MAX_SPEED_MPS, keep_right_m: float = KEEP_RIGHT_M,
                 pid: Pid | None = None, max_omega_radps: float = 1.0) -> None:
        self.max_speed_mps = max_speed_mps
        self.keep_right_m = keep_right_m
        self.max_omega_radps = max_omega_radps
        self.pid = pid or Pid(limit=max_omega_radps)
        self._last_s: float | None = None

    def command(
        self,
        features: Features | None,
        verdict: ZoneVerdict | None,
        *,
        distance_to_go_m: float = math.inf,
        advice: Sequence[FuzzyStateVariable] = (),
        now_s: float = 0.0,
        active: bool = True,
    ) -> MotionCommand:
        """The motion command for this cycle (zero when inactive or in protection)."""
        dt_s = 0.0 if self._last_s is None else max(now_s - self._last_s, 0.0)
        self._last_s = now_s
        if not active or (verdict is not None and verdict.state == ZoneState.PROTECTION):
            self.pid.reset()
            return MotionCommand(0.0, 0.0, now_s, "stopped")
        if features is None or not features.corridor:
            # no corridor in view: creep straight, the zones keep us safe
            v = min(0.2, self.max_speed_mps)
            if verdict is not None and verdict.state == ZoneState.WARNING:
                v = min(v, verdict.speed_limit_mps)
            return MotionCommand(v if distance_to_go_m > 0.3 else 0.0, 0.0, now_s)
        heading = features.navigation_orientation_rad
        heading = 0.0 if not math.isfinite(heading) else heading
        obstacle_m, side = math.inf, 0.0
        for obstacle in features.obstacles:
            d = math.hypot(obstacle.x_m, obstacle.y_m)
            if obstacle.x_m > 0 and d < obstacle_m:
                obstacle_m, side = d, math.copysign(1.0, obstacle.y_m)
        centre = _strength(advice, Advice.CENTRE)
        keep_m = self.keep_right_m
        if math.isfinite(features.width_m):
            keep_m = (1.0 - centre) * keep_m + centre * features.width_m / 2.0
        right_m = features.right_wall_m
        wall_error = (right_m - keep_m) if math.isfinite(right_m) else 0.0
        o = min(obstacle_m, 50.0)
        omega = self.pid.step(heading, dt_s) + STEER_RULES.infer((wall_error, side, o))
        omega = max(-self.max_omega_radps, min(self.max_omega_radps, omega))
        v = SPEED_RULES.infer((o, abs(heading), min(distance_to_go_m, 50.0)))
        v *= 1.0 - 0.5 * _strength(advice, Advice.SLOW)
        v = min(v, self.max_speed_mps)
        if verdict is not None and verdict.state == ZoneState.WARNING:
            v = min(v, verdict.speed_limit_mps)
        return MotionCommand(max(v, 0.0), omega, now_s)
