"""The fuzzy navigator and the heading PID: features + fuzzy state variables -> (v, omega).

A PID follows ROCO's navigation orientation (the paper: "there is no need to consider the
distance from the wall"); two zero-order Sugeno rule bases add the keep-right correction
(0.5 m from the right wall) and obstacle avoidance by side, and set the speed from the
obstacle distance, the heading error and the distance to the target; the fuzzy state
variables (``slow``, ``centre`` with their strengths) then scale the speed and move the
keep-right line. The zone verdict caps the result: slow in the warning zone (its speed
limit), stop in the protection zone. Max speed 0.8 m/s.

Library choice (issue 6: "evaluate scikit-fuzzy and simpful first; an own core only if they
are too slow for the cycle"), measured with this navigator's full rule base — speed (3 inputs,
6 rules) + steering (3 inputs, 7 rules), i.e. one navigator cycle — per cycle:

==============================  ===========  =========================================
implementation                  median (ms)  note
==============================  ===========  =========================================
scikit-fuzzy 0.5 control API    17 - 20      Mamdani + centroid over a sampled universe
simpful 2.12 Sugeno             0.29 - 0.34  the reference (:meth:`SugenoRules.infer_simpful`)
own evaluator (this module)     0.018        the same floats as simpful (5000 random inputs,
                                             tests/executive/test_navigator_sugeno.py)
==============================  ===========  =========================================

Issue 6 alone did not justify an own core (the executive cycle stayed inside its 1 ms with
simpful). Issue 7 does: the simulation runs all five layers at 16 Hz per robot at >= 100x
real time, i.e. <= 0.62 ms per robot cycle in all (two raycasts, five layers, the world),
and simpful's ~0.3 ms was half of it. So :meth:`SugenoRules.infer` is an own evaluator of
the same zero-order Sugeno model (trapezoids, AND = min, weighted average) that repeats
simpful's arithmetic step by step; simpful stays as the reference it is tested against
over random inputs (< 1e-12; in fact equal). scikit-fuzzy (17 ms per cycle) does not fit.
See ``docs/executive.md`` for the benchmark figures.
"""

from __future__ import annotations

import contextlib
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import simpful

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
#: Beyond this heading error (the target's direction relative to the robot's heading) the
#: robot turns on the spot before it drives.
TURN_ON_SPOT_RAD = 0.6
#: Turn rate on the spot (halved in the warning zone; zero in the protection zone).
TURN_OMEGA_RADPS = 0.5
#: A target this close behind is reached by backing up slowly instead of turning round.
REVERSE_M = 1.2
REVERSE_SPEED_MPS = 0.15
#: Where the features' navigation orientation and the target's direction disagree by more
#: than this, the features see another corridor (a junction): steer by the target direction.
FEATURE_AGREE_RAD = 0.35
#: Lane keeping (:func:`pass_lane`): the body's half width, the gap kept to things passed,
#: the least distance of the centre line from a wall, how far ahead obstacles shape the
#: lane, and the look-ahead of the point on the lane the PID steers for (m).
HALF_WIDTH_M = 0.3
PASS_GAP_M = 0.15
LANE_WALL_M = 0.5
PASS_AHEAD_M = 5.0
LANE_LOOKAHEAD_M = 1.5
#: A corridor this wide has room for two robots side by side on its centre line; there,
#: "centred" is HALF_LANE_M right of the centre line (m).
TWO_LANES_M = 3.0
HALF_LANE_M = 0.5
#: The keep-right line blocked this long, the robot leaves it to pass (s); crossing in front
#: of something on the way to the lane, it creeps (m/s).
PASS_WAIT_S = 5.0
NUDGE_M = 0.3
CREEP_MPS = 0.2
#: This close (centre to the obstacle's face) to what blocks the keep-right line, the robot
#: stops and waits (mode ``waiting``): 0.8 m before its front edge, clear of the fields.
WAIT_AT_M = 1.2

INF = math.inf
Term = tuple[float, float, float, float]


class SugenoRules:
    """A zero-order Sugeno rule base: trapezoid terms, AND = min, weighted average.

    ``inputs`` are ``(name, terms, low, high)``: trapezoids ``(a, b, c, d)`` (infinite
    shoulders allowed; they are cut at the universe ``[low, high]``, and inputs are clamped
    into it so a shoulder holds beyond the universe). ``rules`` rows are ``(term index per
    input (-1 = any), output singleton)``. :meth:`infer` returns 0.0 when no rule fires.

    :meth:`infer` is this module's own evaluator of the model (see the module docstring for
    why); :meth:`infer_simpful` evaluates the same rule base with simpful, the reference it
    is tested against. The own evaluator repeats simpful's arithmetic step by step (the
    membership ``(x - a) * (1 / (b - a))`` clipped to [0, 1], ``min`` over a rule's
    conditions, ``sum(w * out * 1.0) / sum(w)`` in rule order), so both give the same floats.
    """

    def __init__(self, inputs: Sequence[tuple[str, Sequence[Term], float, float]],
                 rules: Sequence[tuple[Sequence[int], float]], *, output: str) -> None:
        self.names = [name for name, *_ in inputs]
        self.bounds = [(low, high) for _, _, low, high in inputs]
        self.output = output
        #: Per input, its terms cut at the universe: ``(a, b, c, d)``.
        self.terms: list[list[Term]] = [
            [cast(Term, tuple(min(max(v, low), high) for v in term)) for term in terms]
            for _, terms, low, high in inputs]
        #: Per rule, its conditions ``(input, term)`` and its output singleton.
        self.rules: list[tuple[tuple[tuple[int, int], ...], float]] = [
            (tuple((i, t) for i, t in enumerate(antecedent) if t >= 0), float(value))
            for antecedent, value in rules]
        self._rule_list = list(rules)
        self._system: simpful.FuzzySystem | None = None

    def infer(self, values: Sequence[float]) -> float:
        """Crisp output for crisp ``values`` (one per input, clamped into its universe)."""
        grades = []
        for (low, high), terms, value in zip(self.bounds, self.terms, values, strict=True):
            x = min(max(value, low), high)
            grades.append([_trapezoid(x, a, b, c, d) for a, b, c, d in terms])
        num = 0.0
        den = 0.0
        for conditions, out in self.rules:
            weight = 1.0
            first = True
            for i, t in conditions:
                grade = grades[i][t]
                weight = grade if first else min(weight, grade)
                first = False
            num += weight * out * 1.0
            den += weight
        return 0.0 if den == 0.0 else float(num / den)

    @property
    def system(self) -> simpful.FuzzySystem:
        """The rule base as a simpful ``FuzzySystem`` (the reference; built on first use)."""
        if self._system is None:
            self._system = self._simpful()
        return self._system

    def infer_simpful(self, values: Sequence[float]) -> float:
        """:meth:`infer` evaluated by simpful (the reference implementation)."""
        system = self.system
        for name, (low, high), value in zip(self.names, self.bounds, values, strict=True):
            system.set_variable(name, min(max(value, low), high))
        return float(system.Sugeno_inference([self.output], ignore_warnings=True)[self.output])

    def _simpful(self) -> simpful.FuzzySystem:
        system = simpful.FuzzySystem(show_banner=False, verbose=False)
        for name, terms in zip(self.names, self.terms, strict=True):
            low, high = self.bounds[self.names.index(name)]
            sets = [simpful.FuzzySet(function=simpful.Trapezoidal_MF(*term), term=f"t{i}")
                    for i, term in enumerate(terms)]
            system.add_linguistic_variable(
                name, simpful.LinguisticVariable(sets, universe_of_discourse=[low, high]))
        texts = []
        with contextlib.redirect_stdout(io.StringIO()):  # simpful prints the model type
            for k, (antecedent, value) in enumerate(self._rule_list):
                system.set_crisp_output_value(f"o{k}", float(value))
                conditions = [f"({self.names[i]} IS t{t})" for i, t in enumerate(antecedent)
                              if t >= 0]
                texts.append(f"IF {' AND '.join(conditions)} THEN ({self.output} IS o{k})")
            system.add_rules(texts)
        return system


def _trapezoid(x: float, a: float, b: float, c: float, d: float) -> float:
    """Membership of ``x`` in the trapezoid ``(a, b, c, d)``, as simpful's
    ``Trapezoidal_MF`` computes it (the same operations, clipped to [0, 1])."""
    if x < b:
        ret = (x - a) * (1 / (b - a)) if a != b else 1
    elif b <= x <= c:
        ret = 1
    else:
        ret = 1 + (x - c) * (-1 / (d - c)) if c != d else 1
    return min(1, max(0, ret))


# inputs of the speed rules: obstacle distance, |heading error|, distance to target
OBSTACLE_TERMS: list[Term] = [(-INF, -INF, 0.6, 1.2), (0.6, 1.2, 2.0, 3.0),
                              (2.0, 3.0, INF, INF)]  # near / mid / far (m)
HEADING_TERMS: list[Term] = [(-INF, -INF, 0.15, 0.4), (0.15, 0.4, INF, INF)]  # small/large
TARGET_TERMS: list[Term] = [(-INF, -INF, 0.5, 1.5), (0.5, 1.5, 3.0, 5.0),
                            (3.0, 5.0, INF, INF)]  # near / mid / far (m)
_ANY = -1


def speed_rules() -> SugenoRules:
    """The speed rule base: (obstacle m, |heading error| rad, distance to go m) -> v (m/s)."""
    return SugenoRules(
        [("obstacle", OBSTACLE_TERMS, 0.0, 50.0), ("heading", HEADING_TERMS, 0.0, math.pi),
         ("target", TARGET_TERMS, 0.0, 50.0)],
        [
            ((0, _ANY, _ANY), 0.0),
            ((1, _ANY, _ANY), 0.25),
            ((2, 1, _ANY), 0.25),
            ((2, 0, 0), 0.2),
            ((2, 0, 1), 0.5),
            ((2, 0, 2), 0.8),
        ],
        output="speed",
    )


# inputs of the steering correction: right-wall error (m, + = too far from it), obstacle
# side (-1 right .. +1 left) and obstacle distance
WALL_TERMS: list[Term] = [(-INF, -INF, -0.3, -0.05), (-0.3, -0.05, 0.05, 0.3),
                          (0.05, 0.3, INF, INF)]
SIDE_TERMS: list[Term] = [(-INF, -INF, -0.5, 0.0), (0.0, 0.5, INF, INF)]  # right / left


def steer_rules() -> SugenoRules:
    """The steering correction: (wall error m, obstacle side, obstacle m) -> omega (rad/s)."""
    return SugenoRules(
        [("wall", WALL_TERMS, -10.0, 10.0), ("side", SIDE_TERMS, -1.0, 1.0),
         ("obstacle", OBSTACLE_TERMS, 0.0, 50.0)],
        [
            ((0, _ANY, 2), 0.25),   # too close to the right wall: turn left
            ((1, _ANY, 2), 0.0),
            ((2, _ANY, 2), -0.25),  # too far from it: turn right
            ((_ANY, 0, 0), 0.6),    # obstacle near on the right: turn left
            ((_ANY, 1, 0), -0.6),   # near on the left: turn right
            ((_ANY, 0, 1), 0.3),
            ((_ANY, 1, 1), -0.3),
        ],
        output="steer",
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


@dataclass(frozen=True)
class Lane:
    """Where to drive across the corridor, and what is in the way there.

    ``lane_m`` is the distance of the robot's centre line from the right wall;
    ``obstacle_m`` the distance ahead of the nearest obstacle on the lane (``inf``: none);
    ``sweep_m`` the
    nearest obstacle in the band the body crosses on its way to the lane (a robot coming
    head-on while we move over: pass it slowly); ``passing`` whether the lane left the
    keep-right line to pass something; ``blocked`` whether the keep-right line is blocked.
    """

    lane_m: float
    obstacle_m: float = math.inf
    sweep_m: float = math.inf
    passing: bool = False
    blocked: bool = False


def pass_lane(features: Features, keep_m: float, *, may_pass: bool = True,
              half_width_m: float = HALF_WIDTH_M, gap_m: float = PASS_GAP_M,
              wall_m: float = LANE_WALL_M, ahead_m: float = PASS_AHEAD_M) -> Lane | None:
    """The lane to drive in: the keep-right line ``keep_m`` off the right wall, moved aside
    just enough to pass what stands in the corridor ahead.

    Every obstacle less than ``ahead_m`` ahead (or beside the body) blocks the centre-line
    positions closer than ``half_width_m`` plus ``gap_m`` to its points across the corridor
    (from the gaps to the walls the extractor measured; else its size taken as its width
    around its centre). Two robots
    meeting in a 2 m corridor both stay on their keep-right lines (0.5 m off the right
    wall: 0.46 m between the bodies) and pass at speed. Where the keep-right line is
    blocked, the robot keeps it and waits (the obstacle on it sets the speed) unless
    ``may_pass``: then the lane is the free position nearest the keep-right line that keeps
    ``wall_m`` off both walls — the navigator allows that after :data:`PASS_WAIT_S`, so a
    robot coming on the wrong side has time to move over to its own right first, and the
    two do not dodge into each other. A shift of at most :data:`NUDGE_M` (past something
    standing by the wall) is taken at once. ``None``: no walls to measure from. O(obstacles) —
    ROCO reports a handful per scan.
    """
    right_m, width_m = features.right_wall_m, features.width_m
    wall = features.wall_orientation_rad
    if not (math.isfinite(right_m) and math.isfinite(width_m) and math.isfinite(wall)):
        return None
    c, s = math.cos(wall), math.sin(wall)
    low_m, high_m = wall_m, width_m - wall_m
    if low_m > high_m:
        low_m = high_m = width_m / 2.0
    blocked: list[tuple[float, float, float]] = []  # (from, to, ahead)
    for obstacle in features.obstacles:
        ahead = obstacle.x_m * c + obstacle.y_m * s
        if not -half_width_m < ahead < ahead_m:
            continue
        if math.isfinite(obstacle.right_gap_m) and math.isfinite(obstacle.left_gap_m):
            # its points' extent across the corridor (the extractor measured the gaps)
            lo = obstacle.right_gap_m - half_width_m - gap_m
            hi = width_m - obstacle.left_gap_m + half_width_m + gap_m
        else:  # only its size: as wide as it is long, around its centre
            offset = right_m - obstacle.x_m * s + obstacle.y_m * c  # off the right wall
            reach = obstacle.extent_m / 2.0 + half_width_m + gap_m
            lo, hi = offset - reach, offset + reach
        blocked.append((lo, hi, ahead))

    def is_free(x: float) -> bool:
        return not any(lo < x < hi for lo, hi, _ in blocked)

    keep = min(max(keep_m, low_m), high_m)
    keep_free = is_free(keep)
    lane_m = keep
    if not keep_free:
        free = [edge for lo, hi, _ in blocked for edge in (lo, hi)
                if low_m <= edge <= high_m and is_free(edge)]
        if free:
            nearest = min(free, key=lambda x: (abs(x - keep), x))
            if may_pass or abs(nearest - keep) <= NUDGE_M:
                lane_m = nearest  # a nudge past something by the wall needs no wait
    obstacle_m = sweep_m = math.inf
    sweep_lo, sweep_hi = min(right_m, lane_m), max(right_m, lane_m)
    for lo, hi, ahead in blocked:
        if ahead <= 0.0:
            continue
        if lo < lane_m < hi:
            obstacle_m = min(obstacle_m, ahead)
        elif lo < sweep_hi and hi > sweep_lo:
            sweep_m = min(sweep_m, ahead)
    return Lane(lane_m, obstacle_m, sweep_m, passing=abs(lane_m - keep) > 1e-9,
                blocked=not keep_free)


def centre_line_m(width_m: float) -> float:
    """Where "drive centred" puts the robot, off the right wall: the centre of a corridor,
    but in one wide enough for two lanes (:data:`TWO_LANES_M`, a hall) a lane's width right
    of it, so two robots crossing a hall on its "centre line" pass each other."""
    if width_m >= TWO_LANES_M:
        return width_m / 2.0 - HALF_LANE_M
    return width_m / 2.0


def _nearest_ahead(features: Features) -> tuple[float, float]:
    """Distance and side (+1 left, -1 right) of the nearest obstacle ahead (no walls known)."""
    obstacle_m, side = math.inf, 0.0
    for obstacle in features.obstacles:
        d = math.hypot(obstacle.x_m, obstacle.y_m)
        if obstacle.x_m > 0 and d < obstacle_m:
            obstacle_m, side = d, math.copysign(1.0, obstacle.y_m)
    return obstacle_m, side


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
        self.speed_rules = speed_rules()
        self.steer_rules = steer_rules()
        self._last_s: float | None = None
        self._blocked_since_s: float | None = None
        self._blocked_seen_s = 0.0

    def _may_pass(self, now_s: float) -> bool:
        """Whether the keep-right line has been blocked for :data:`PASS_WAIT_S`."""
        return self._blocked_since_s is not None and now_s - self._blocked_since_s >= PASS_WAIT_S

    def _lane_blocked(self, lane: Lane | None, now_s: float) -> None:
        # a scan or two without the obstacle (ROCO's clusters flicker) does not restart
        # the wait; a second free does
        if lane is not None and lane.blocked:
            if self._blocked_since_s is None:
                self._blocked_since_s = now_s
            self._blocked_seen_s = now_s
        elif self._blocked_since_s is not None and now_s - self._blocked_seen_s > 1.0:
            self._blocked_since_s = None

    def command(
        self,
        features: Features | None,
        verdict: ZoneVerdict | None,
        *,
        distance_to_go_m: float = math.inf,
        heading_error_rad: float | None = None,
        advice: Sequence[FuzzyStateVariable] = (),
        now_s: float = 0.0,
        active: bool = True,
    ) -> MotionCommand:
        """The motion command for this cycle (zero when inactive or in protection).

        ``distance_to_go_m`` is signed: positive when the target lies ahead, negative when it
        lies behind the robot. ``heading_error_rad`` is the direction the robot should drive
        in, relative to its heading (left > 0; ``None``: unknown, i.e. straight ahead when
        the target is ahead, behind when it is behind). Beyond :data:`TURN_ON_SPOT_RAD` the
        robot turns on the spot (slowly; not in the protection zone), except that a target
        less than :data:`REVERSE_M` straight behind is reached by backing up slowly.
        """
        dt_s = 0.0 if self._last_s is None else max(now_s - self._last_s, 0.0)
        self._last_s = now_s
        if not active or (verdict is not None and verdict.state == ZoneState.PROTECTION):
            self.pid.reset()
            return MotionCommand(0.0, 0.0, now_s, "stopped")
        warning = verdict is not None and verdict.state == ZoneState.WARNING
        behind = distance_to_go_m < 0.0
        given = heading_error_rad is not None
        if heading_error_rad is None:
            heading_error_rad = math.pi if behind else 0.0
        if abs(heading_error_rad) > TURN_ON_SPOT_RAD:
            self.pid.reset()
            if behind and -distance_to_go_m <= REVERSE_M and (
                    abs(heading_error_rad) > math.pi - TURN_ON_SPOT_RAD):
                v = -min(REVERSE_SPEED_MPS, -distance_to_go_m)
                return MotionCommand(v, 0.0, now_s, "reversing")
            omega = min(TURN_OMEGA_RADPS, self.max_omega_radps) * (0.5 if warning else 1.0)
            omega = math.copysign(min(omega, max(abs(heading_error_rad), 0.2)),
                                  heading_error_rad)
            return MotionCommand(0.0, omega, now_s, "turning")
        distance_to_go_m = abs(distance_to_go_m)
        if features is None or not features.corridor:
            # no corridor in view: creep straight, the zones keep us safe
            v = min(0.2, self.max_speed_mps)
            if warning:
                v = min(v, verdict.speed_limit_mps)  # type: ignore[union-attr]
            omega = max(-TURN_OMEGA_RADPS, min(TURN_OMEGA_RADPS, heading_error_rad))
            return MotionCommand(v if distance_to_go_m > 0.3 else 0.0, omega, now_s)
        heading = features.navigation_orientation_rad
        heading = heading_error_rad if not math.isfinite(heading) else heading
        walls_rule = not (given and abs(heading - heading_error_rad) > FEATURE_AGREE_RAD)
        if not walls_rule:
            heading = heading_error_rad  # the walls in view are another corridor's
        centre = _strength(advice, Advice.CENTRE)
        keep_m = self.keep_right_m
        if math.isfinite(features.width_m):
            keep_m = (1.0 - centre) * keep_m + centre * centre_line_m(features.width_m)
        lane = (pass_lane(features, keep_m, may_pass=self._may_pass(now_s))
                if walls_rule else None)
        self._lane_blocked(lane, now_s)
        if lane is not None:
            # follow the lane: steer for a point LANE_LOOKAHEAD_M ahead on it, along the walls
            heading = features.wall_orientation_rad - math.atan2(
                features.right_wall_m - lane.lane_m, LANE_LOOKAHEAD_M)
            obstacle_m = lane.obstacle_m
        else:
            obstacle_m, side = _nearest_ahead(features)
            right_m = features.right_wall_m
            wall_error = (right_m - keep_m) if math.isfinite(right_m) else 0.0
        o = min(obstacle_m, 50.0)
        omega = self.pid.step(heading, dt_s)
        if lane is None:  # the lane already keeps right and passes obstacles by side
            omega += self.steer_rules.infer((wall_error, side, o))
        omega = max(-self.max_omega_radps, min(self.max_omega_radps, omega))
        v = self.speed_rules.infer((o, abs(heading), min(distance_to_go_m, 50.0)))
        if lane is not None and lane.sweep_m < PASS_AHEAD_M:
            v = min(v, CREEP_MPS)  # moving over in front of something: slowly
        if lane is not None and lane.blocked and not lane.passing and (
                lane.obstacle_m < WAIT_AT_M) and not self._may_pass(now_s):
            # held up on the keep-right line: wait for it to clear before passing (after
            # PASS_WAIT_S with no lane free either, the robot counts as blocked: recovery)
            return MotionCommand(0.0, 0.0, now_s, "waiting")
        v *= 1.0 - 0.5 * _strength(advice, Advice.SLOW)
        v = min(v, self.max_speed_mps)
        if verdict is not None and verdict.state == ZoneState.WARNING:
            v = min(v, verdict.speed_limit_mps)
        return MotionCommand(max(v, 0.0), omega, now_s)
