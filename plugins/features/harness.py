"""The accuracy harness of the layer II extractors (``ariadne bench features``).

Synthetic part: corridors along the world x axis made of plain segments and scanned with the
simulated laser (361 beams over 180 degrees, Gaussian range noise 1-3 cm, some dropouts),
with ground truth: straight corridors of several widths, door frames, niches, protrusions,
fire extinguishers, a person (circle), a robot (box), the end of the corridor, curved
corridors, the robot off-centre and rotated up to +-45 degrees. A truth landmark counts only
when the noise-free scan sees it (at least 3 beams on its back or front face, and for a
recess a beam on the wall before and after it); a detection of a landmark that exists but is
not counted is neither a hit nor a false alarm.

Matching: a detection matches a truth landmark of the same type and side whose centre lies
within ``gate_m`` (0.25 m) along the corridor; the position error is that along-corridor
distance. An obstacle counts as classified when a detection lies within 0.6 m of a seen
truth obstacle and has its class.

Real part: the three SLAM-corrected CARMEN logs in ``../shared/data/laser/`` (no labels). In
these axis-aligned buildings the wall orientation plus the pose heading must be constant
modulo 90 degrees, and consecutive scans must agree with the pose change; reported as the
median and 95th percentile of the deviations, with the share of scans with a corridor.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from executive.datatypes import Features, LandmarkType, ObstacleClass, Pose, ProcessedScan
from executive.interfaces import FeatureExtractor
from plugins.features.corridor import processed_from_scan
from plugins.features.roco import RocoExtractor, RocoOptions
from plugins.features.split_merge import SplitMergeExtractor
from plugins.sensors.simulated_laser import Box, Circle, SimulatedLaserSensor, raycast

SHARED_LOGS = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "laser"
LOG_NAMES = ("intel-corrected.log.gz", "freiburg-079-corrected.log.gz", "csail-corrected.log.gz")
SPAN_BINS = ((0.0, 2.0), (2.0, 5.0), (5.0, math.inf))

# Per landmark type: depth (m), length along the wall (m), recess (else a bump).
_SHAPES = {
    LandmarkType.DOOR: (0.12, 1.0, True),
    LandmarkType.NICHE: (0.4, 1.8, True),
    LandmarkType.PROTRUSION: (0.25, 0.6, False),
    LandmarkType.FIRE_EXTINGUISHER: (0.12, 0.25, False),
}


@dataclass(frozen=True)
class TruthLandmark:
    """A landmark of a synthetic corridor: world centre along x, side and the faces to see."""

    type: LandmarkType
    side: str | None
    x_m: float
    y_m: float
    key: tuple[int, ...]
    neighbours: tuple[int, ...] = ()


@dataclass
class Case:
    """One synthetic scan with its ground truth."""

    group: str
    pose: Pose
    width_m: float
    wall_rad: float
    scan: ProcessedScan
    landmarks: list[TruthLandmark]
    obstacles: list[tuple[float, float, ObstacleClass]]
    curved: bool = False


@dataclass
class _Stats:
    found: int = 0
    total: int = 0
    orient: list[tuple[float, float]] = field(default_factory=list)  # (span, err deg)
    width: list[float] = field(default_factory=list)
    tp: int = 0
    fp: int = 0
    fn: int = 0
    pos: list[float] = field(default_factory=list)
    obst_ok: int = 0
    obst_total: int = 0
    curved_orient: list[float] = field(default_factory=list)
    curved_width: list[float] = field(default_factory=list)
    misses: dict[str, int] = field(default_factory=dict)  # miss class -> count
    false_alarms: dict[str, int] = field(default_factory=dict)  # detected type -> count

    def count(self, table: dict[str, int], key: str) -> None:
        """Add one to ``table[key]``."""
        table[key] = table.get(key, 0) + 1


# --------------------------------------------------------------------------- corridors


class _Builder:
    def __init__(self) -> None:
        self.segments: list[list[float]] = []

    def add(self, x0: float, y0: float, x1: float, y1: float) -> int:
        self.segments.append([x0, y0, x1, y1])
        return len(self.segments) - 1


def straight_corridor(
    rng: np.random.Generator, width_m: float, *, features: bool, end_m: float | None,
    length_m: float = 40.0,
) -> tuple[np.ndarray, list[TruthLandmark]]:
    """Segments of a straight corridor along +x (walls at y = +-width/2) and its landmarks."""
    b = _Builder()
    truth: list[TruthLandmark] = []
    stop = end_m if end_m is not None else length_m
    for side, sign in (("left", 1.0), ("right", -1.0)):
        wall_y = sign * width_m / 2.0
        x = -5.0
        pos = float(rng.uniform(0.5, 2.5))
        prev = -1
        while features and pos < stop - 2.5:
            kind = list(_SHAPES)[int(rng.integers(len(_SHAPES)))]
            depth, length, recess = _SHAPES[kind]
            prev = b.add(x, wall_y, pos, wall_y)
            d = sign * (depth if recess else -depth)
            b.add(pos, wall_y, pos, wall_y + d)
            key = b.add(pos, wall_y + d, pos + length, wall_y + d)
            b.add(pos + length, wall_y + d, pos + length, wall_y)
            nxt = len(b.segments)  # the wall piece that follows
            truth.append(TruthLandmark(kind, side, pos + length / 2.0, wall_y, (key,),
                                       (prev, nxt) if recess else ()))
            x = pos + length
            pos = x + float(rng.uniform(1.5, 5.0))
        b.add(x, wall_y, stop, wall_y)
    if end_m is not None:
        key = b.add(end_m, -width_m / 2.0, end_m, width_m / 2.0)
        truth.append(TruthLandmark(LandmarkType.END_OF_CORRIDOR, None, end_m, 0.0, (key,)))
    return np.array(b.segments), truth


def curved_corridor(width_m: float, radius_m: float) -> np.ndarray:
    """A corridor bending left on an arc of ``radius_m`` (centre line), starting along +x."""
    t = np.linspace(-0.3, 1.2, 200)
    segs = []
    for r in (radius_m - width_m / 2.0, radius_m + width_m / 2.0):
        px = r * np.sin(t)
        py = radius_m - r * np.cos(t)
        segs.append(np.stack([px[:-1], py[:-1], px[1:], py[1:]], axis=1))
    return np.vstack(segs)


def make_cases(count: int, *, seed: int = 7) -> list[Case]:
    """``count`` synthetic scans spread over the scenario groups."""
    rng = np.random.default_rng(seed)
    groups = ("straight", "landmarks", "person", "robot", "end", "curved")
    cases = []
    for i in range(count):
        group = groups[i % len(groups)]
        width = float(rng.choice([1.6, 2.0, 2.5, 3.2]))
        end = float(rng.uniform(7.0, 14.0)) if group == "end" else None
        curved = group == "curved"
        truth: list[TruthLandmark] = []
        if curved:
            segs = curved_corridor(width, float(rng.uniform(15.0, 30.0)))
        else:
            segs, truth = straight_corridor(
                rng, width, features=group in ("landmarks", "end"), end_m=end
            )
        yaw = float(rng.uniform(-math.pi / 4, math.pi / 4))
        lateral = float(rng.uniform(-1.0, 1.0)) * (width / 2.0 - 0.45)
        pose = Pose(float(rng.uniform(0.0, 3.0)) if not curved else 0.0, lateral, yaw)
        dynamic: list[Any] = []
        obstacles: list[tuple[float, float, ObstacleClass]] = []
        if group in ("person", "robot"):
            ox = pose.x_m + float(rng.uniform(2.0, 7.0))
            oy = float(rng.uniform(-1.0, 1.0)) * max(width / 2.0 - 0.6, 0.05)
            if group == "person":
                dynamic.append(Circle(ox, oy, float(rng.uniform(0.18, 0.25))))
                obstacles.append((ox, oy, ObstacleClass.PERSON))
            else:
                dynamic.append(Box(ox, oy, 0.9, 0.7, float(rng.uniform(-0.3, 0.3))))
                obstacles.append((ox, oy, ObstacleClass.ROBOT))
        sensor = SimulatedLaserSensor(
            segments=segs,
            noise_std_m=float(rng.uniform(0.01, 0.03)),
            dropout_prob=float(rng.choice([0.0, 0.02])),
            seed=int(rng.integers(1 << 30)),
        )
        clean, hits = sensor.ranges_at(pose, dynamic=dynamic, return_hits=True)
        scan = sensor.scan_at(pose, float(i), dynamic=dynamic)
        seen = [t for t in truth if _visible(t, hits) and _in_sight(t, sensor, pose, segs)]
        seen_obst = [ob for j, ob in enumerate(obstacles) if _obstacle_seen(j, dynamic, hits)]
        cases.append(
            Case(group, pose, width, _wrap_half(-yaw), processed_from_scan(scan), seen,
                 seen_obst, curved)
        )
        cases[-1].all_landmarks = truth  # type: ignore[attr-defined]
    return cases


def _visible(t: TruthLandmark, hits: np.ndarray) -> bool:
    need = 6 if t.type is LandmarkType.END_OF_CORRIDOR else 3
    if int(np.isin(hits, t.key).sum()) < need:
        return False
    return all(int((hits == n).sum()) >= 1 for n in t.neighbours)


def _in_sight(
    t: TruthLandmark, sensor: SimulatedLaserSensor, pose: Pose, segments: np.ndarray
) -> bool:
    """Whether the whole landmark lies in the field of view and in line of sight.

    Seven points from 5 % to 95 % along its face (for a bump or the end wall: the face the
    corridor sees; for a recess: its mouth on the wall line, since the jambs always shade
    part of its back) must lie inside the sensor's field of view and within its range, and
    the ray to each must reach it: end on that face, or for a mouth pass nothing nearer. A
    landmark cut off by the field of view (a protrusion beside or behind the robot) or partly
    hidden behind another one cannot be typed or placed from the scan, so it is neither a
    hit nor a miss.
    """
    origin = pose.compose(sensor.mount)
    recess = bool(t.neighbours)
    for key in t.key:
        x0, y0, x1, y1 = segments[key]
        if recess:
            y0 = y1 = t.y_m
        f = np.linspace(0.05, 0.95, 7)
        px, py = x0 + f * (x1 - x0), y0 + f * (y1 - y0)
        dx, dy = px - origin.x_m, py - origin.y_m
        dist = np.hypot(dx, dy)
        rel = np.arctan2(dy, dx) - origin.yaw_rad
        rel = (rel + math.pi) % math.tau - math.pi
        if np.any(np.abs(rel) > sensor.fov_rad / 2.0) or np.any(dist > sensor.max_range_m):
            return False
        for a, d in zip(rel.tolist(), dist.tolist(), strict=True):
            rng_m, hit = raycast(
                (origin.x_m, origin.y_m), origin.yaw_rad, np.array([a]), segments,
                max_range_m=sensor.max_range_m, return_hits=True,
            )
            if recess and float(rng_m[0]) < d - 1e-6:
                return False
            if not recess and int(hit[0]) != key:
                return False
    return True


def _obstacle_seen(j: int, dynamic: Sequence[Any], hits: np.ndarray) -> bool:
    if isinstance(dynamic[j], Circle):
        return int((hits == -2 - j).sum()) >= 3
    return int((hits <= -1000).sum()) >= 3


def _wrap_half(a: float) -> float:
    r = math.remainder(a, math.pi)
    return math.pi / 2 if r == -math.pi / 2 else r


# --------------------------------------------------------------------------- evaluation


def evaluate(extractor: FeatureExtractor, cases: Sequence[Case], *, gate_m: float = 0.25) -> _Stats:
    """Run ``extractor`` on every case and collect the accuracy figures."""
    st = _Stats()
    for case in cases:
        f = extractor.extract(case.scan)
        st.total += 1
        if not f.corridor:
            st.fn += len(case.landmarks)
            for t in case.landmarks:
                st.count(st.misses, f"{t.type.value} (no corridor: {_reason_class(f.reason)})")
            st.obst_total += len(case.obstacles)
            continue
        st.found += 1
        err = abs(math.degrees(_wrap_half(f.wall_orientation_rad - case.wall_rad)))
        if case.curved:
            st.curved_orient.append(err)
            st.curved_width.append(abs(f.width_m - case.width_m))
            continue
        st.orient.append((f.quality_m, err))
        st.width.append(abs(f.width_m - case.width_m))
        _score_landmarks(st, f, case, gate_m)
        for ox, oy, cls in case.obstacles:
            st.obst_total += 1
            for ob in f.obstacles:
                w = case.pose.compose(Pose(ob.x_m, ob.y_m))
                if math.hypot(w.x_m - ox, w.y_m - oy) <= 0.6 and ob.cls is cls:
                    st.obst_ok += 1
                    break
    return st


def _score_landmarks(st: _Stats, f: Features, case: Case, gate_m: float) -> None:
    truth = list(case.landmarks)
    hidden = [t for t in getattr(case, "all_landmarks", []) if t not in truth]
    used = [False] * len(truth)
    for lm in f.landmarks:
        if lm.type is LandmarkType.BRANCH:
            st.fp += 1
            st.count(st.false_alarms, lm.type.value)
            continue
        w = case.pose.compose(Pose(lm.x_m, lm.y_m))
        best, best_d = -1, gate_m
        for j, t in enumerate(truth):
            if used[j] or t.type is not lm.type or t.side != lm.side:
                continue
            d = abs(w.x_m - t.x_m)
            if d <= best_d and abs(w.y_m - t.y_m) <= 0.6:
                best, best_d = j, d
        if best >= 0:
            used[best] = True
            st.tp += 1
            st.pos.append(best_d)
        elif not any(t.side == lm.side and abs(w.x_m - t.x_m) <= gate_m for t in hidden):
            # A landmark that exists but is not counted (out of sight in part) may be typed
            # from what is visible of it (a protrusion cut off by the field of view looks like
            # a fire extinguisher): neither a hit nor a false alarm.
            st.fp += 1
            st.count(st.false_alarms, lm.type.value)
    st.fn += used.count(False)
    for t, hit in zip(truth, used, strict=True):
        if not hit:
            st.count(st.misses, _miss_class(t, case))


def _miss_class(t: TruthLandmark, case: Case) -> str:
    """A missed landmark's class: its type and how far along the corridor from the robot."""
    along = abs(t.x_m - case.pose.x_m)
    where = "beside the robot" if along < 1.0 else ("1-4 m" if along < 4.0 else "beyond 4 m")
    return f"{t.type.value} {where}"


def _reason_class(reason: str | None) -> str:
    """A no-corridor reason without its numbers."""
    return "".join(ch for ch in (reason or "") if not (ch.isdigit() or ch == ".")).strip()


# --------------------------------------------------------------------------- real logs


def real_log_checks(
    extractor_factory: Callable[[], FeatureExtractor], *, limit: int | None = None,
    folder: Path = SHARED_LOGS,
) -> dict[str, dict[str, float]] | str:
    """Consistency of the extractor on the real logs; a string says why they were skipped."""
    if not folder.is_dir():
        return f"skipped: {folder} is absent"
    try:
        from executive.pluginmanager import load_catalog

        carmen = load_catalog().get("sensor", "carmen")
    except Exception:  # a broken catalog elsewhere must not hide the logs: import directly
        try:
            from plugins.sensors.carmen_log import CarmenLogSensor as carmen
        except ImportError as exc:
            return f"skipped: no carmen replay sensor ({exc})"
    out: dict[str, dict[str, float]] = {}
    for name in LOG_NAMES:
        path = folder / name
        if not path.exists():
            continue
        sensor = carmen(path=path)
        extractor = extractor_factory()
        prev: Features | None = None
        sums: list[float] = []
        steps: list[float] = []
        last: tuple[float, float] | None = None
        total = found = 0
        sensor.open()
        try:
            for scan in sensor.scans():
                if limit is not None and total >= limit:
                    break
                total += 1
                f = extractor.extract(processed_from_scan(scan), previous=prev)
                prev = f
                pose = scan.reference_pose or scan.odometry
                if not f.corridor or pose is None:
                    last = None
                    continue
                found += 1
                heading = pose.yaw_rad + scan.sensor_pose.yaw_rad
                sums.append(f.wall_orientation_rad + heading)
                if last is not None:
                    steps.append(
                        _wrap_half((f.wall_orientation_rad - last[0]) + (heading - last[1]))
                    )
                last = (f.wall_orientation_rad, heading)
        finally:
            sensor.close()
        s = np.array(sums)
        if s.size:
            mean4 = math.atan2(np.sin(4 * s).mean(), np.cos(4 * s).mean())
            dev = np.abs(np.degrees(np.remainder(s - mean4 / 4 + math.pi / 4, math.pi / 2)
                                    - math.pi / 4))
        else:
            dev = np.array([math.nan])
        st = np.degrees(np.abs(np.array(steps))) if steps else np.array([math.nan])
        out[name.split("-")[0]] = {
            "scans": float(total),
            "corridor_rate": found / total if total else math.nan,
            "axis_dev_median_deg": float(np.median(dev)),
            "axis_dev_p95_deg": float(np.percentile(dev, 95)),
            "step_dev_median_deg": float(np.median(st)),
            "step_dev_p95_deg": float(np.percentile(st, 95)),
        }
    return out


# --------------------------------------------------------------------------- throughput


def throughput(extractor: FeatureExtractor, scans: Sequence[ProcessedScan], *,
               min_time_s: float = 0.5) -> float:
    """Scans per second of ``extractor.extract`` over ``scans`` (single-scan API, best run)."""
    return throughput_stats(extractor, scans, min_time_s=min_time_s)[0]


def throughput_stats(
    extractor: FeatureExtractor, scans: Sequence[ProcessedScan], *, min_time_s: float = 0.5,
    repeats: int = 7, batch: bool = False,
) -> tuple[float, float]:
    """Best and median scans per second over ``repeats`` timed runs of about equal length.

    One untimed pass first (it compiles or loads ROCO's kernels). The machine is shared, so
    the best run is the figure closest to one free core and the median shows the spread.
    With ``batch`` (an extractor with ``extract_batch``, all scans of equal length) the
    scans go through the batch API as one ``(M, N)`` array per run.
    """
    for scan in scans[:3]:
        extractor.extract(scan)
    per_run = max(min_time_s / max(repeats, 1), 1e-3)
    if batch:
        xs = np.stack([s.x_m for s in scans])
        ys = np.stack([s.y_m for s in scans])
        extractor.extract_batch(xs, ys)  # type: ignore[attr-defined]
    rates = []
    for _ in range(max(repeats, 1)):
        done = 0
        start = time.perf_counter()
        elapsed = 0.0
        while elapsed < per_run:
            if batch:
                extractor.extract_batch(xs, ys)  # type: ignore[attr-defined]
            else:
                for scan in scans:
                    extractor.extract(scan)
            done += len(scans)
            elapsed = time.perf_counter() - start
        rates.append(done / elapsed)
    return float(np.max(rates)), float(np.median(rates))


# --------------------------------------------------------------------------- the run


VARIANTS: dict[str, Callable[[], FeatureExtractor]] = {
    "roco": RocoExtractor,
    "roco_core": lambda: RocoExtractor(options=RocoOptions.core()),
    "roco_iterate": lambda: RocoExtractor(iterate=True, subbin=False, fit=False),
    "roco_iterate_subbin": lambda: RocoExtractor(iterate=True, subbin=True, fit=False),
    "split_merge": SplitMergeExtractor,
}


def _summary(st: _Stats) -> dict[str, float]:
    def stat(values: Sequence[float], fn: Callable[[np.ndarray], float]) -> float:
        return float(fn(np.asarray(values))) if len(values) else math.nan

    out: dict[str, float] = {"robustness": st.found / st.total if st.total else math.nan}
    for lo, hi in SPAN_BINS:
        errs = [e for s, e in st.orient if lo <= s < hi]
        tag = f"span_{int(lo)}_{'inf' if hi == math.inf else int(hi)}"
        out[f"orientation_mean_deg_{tag}"] = stat(errs, np.mean)
        out[f"orientation_max_deg_{tag}"] = stat(errs, np.max)
        out[f"n_{tag}"] = float(len(errs))
    far = [e for s, e in st.orient if s > 5.0]
    out["orientation_mean_deg"] = stat(far, np.mean)
    out["orientation_max_deg"] = stat(far, np.max)
    out["orientation_all_mean_deg"] = stat([e for _, e in st.orient], np.mean)
    out["width_median_err_m"] = stat(st.width, np.median)
    out["width_p95_err_m"] = stat(st.width, lambda a: np.percentile(a, 95))
    out["landmark_recall"] = st.tp / (st.tp + st.fn) if st.tp + st.fn else math.nan
    out["landmark_precision"] = st.tp / (st.tp + st.fp) if st.tp + st.fp else math.nan
    out["landmark_pos_median_m"] = stat(st.pos, np.median)
    out["landmark_pos_within_10cm"] = (
        sum(p <= 0.10 for p in st.pos) / len(st.pos) if st.pos else math.nan
    )
    out["obstacle_class_accuracy"] = st.obst_ok / st.obst_total if st.obst_total else math.nan
    out["curved_orientation_mean_deg"] = stat(st.curved_orient, np.mean)
    out["curved_width_median_err_m"] = stat(st.curved_width, np.median)
    out["landmark_misses"] = float(st.fn)
    out["landmark_false_alarms"] = float(st.fp)
    return out


def run_harness(*, quick: bool = False, real_logs: bool = True) -> dict[str, Any]:
    """The whole harness: per-variant accuracy, throughput, real-log checks."""
    cases = make_cases(60 if quick else 600)
    results: dict[str, Any] = {"cases": len(cases), "variants": {}, "real": {}}
    sample = [c.scan for c in cases[: 30 if quick else 120]]
    for name, factory in VARIANTS.items():
        stats = evaluate(factory(), cases)
        summary = _summary(stats)
        results.setdefault("misses", {})[name] = dict(sorted(stats.misses.items()))
        results.setdefault("false_alarms", {})[name] = dict(sorted(stats.false_alarms.items()))
        best, median = throughput_stats(factory(), sample, min_time_s=0.3 if quick else 2.0)
        summary["scans_per_s"] = best
        summary["scans_per_s_median"] = median
        if name == "roco":
            summary["batch_scans_per_s"], summary["batch_scans_per_s_median"] = (
                throughput_stats(factory(), sample, min_time_s=0.3 if quick else 2.0,
                                 batch=True))
        results["variants"][name] = summary
    if real_logs:
        for name in ("roco", "split_merge"):
            results["real"][name] = real_log_checks(
                VARIANTS[name], limit=40 if quick else 400
            )
    return results


def format_table(results: dict[str, Any]) -> str:
    """The harness table as plain text (one row per figure, one column per variant)."""
    variants = results["variants"]
    names = list(variants)
    keys = list(next(iter(variants.values())))
    lines = [f"features harness: {results['cases']} synthetic scans (361 beams, noise 1-3 cm)"]
    lines.append(f"{'figure':38s}" + "".join(f"{n:>20s}" for n in names))
    for key in keys:
        row = f"{key:38s}"
        for n in names:
            v = variants[n].get(key, math.nan)
            row += f"{v:20.4g}" if isinstance(v, float) and math.isfinite(v) else f"{'-':>20s}"
        lines.append(row)
    for label, table in (("misses", results.get("misses", {})),
                         ("false alarms", results.get("false_alarms", {}))):
        for name in ("roco", "split_merge"):
            if table.get(name):
                lines.append(f"{name} landmark {label}: "
                             + ", ".join(f"{k} x{v}" for k, v in table[name].items()))
    for name, real in results.get("real", {}).items():
        if isinstance(real, str):
            lines.append(f"real logs ({name}): {real}")
            continue
        for log_name, figs in real.items():
            lines.append(
                f"real {name:12s} {log_name:9s} "
                + "  ".join(f"{k}={v:.3g}" for k, v in figs.items())
            )
    return "\n".join(lines)
