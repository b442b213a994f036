"""The compiled ray cast of :mod:`plugins.sensors.simulated_laser` (numba).

Kept apart so that listing the plugins (every command imports each plugin module) does not
import numba; :func:`plugins.sensors.simulated_laser._cast_group` imports it on the first
cast.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def interval_beams(lo: float, width: float, shift: float, first: float, step: float,
                   n_beams: int) -> tuple[int, int]:
    """First and last beam index inside ``[lo + shift, lo + shift + width]`` (as
    :func:`plugins.sensors.simulated_laser._beam_pairs` computes them)."""
    start = lo + shift
    i0 = int(math.ceil((start - first) / step - 1e-9))
    i1 = int(math.floor((start + width - first) / step + 1e-9))
    return max(i0, 0), min(i1, n_beams - 1)


@njit(cache=True)
def cast_kernel(static_seg: np.ndarray, ids_all: np.ndarray, id_starts: np.ndarray,
                extra_seg: np.ndarray, origins: np.ndarray, dirs_x: np.ndarray,
                dirs_y: np.ndarray, first: float, step: float, circles: np.ndarray,
                max_range_m: float, ranges: np.ndarray, hits: np.ndarray) -> None:
    """:func:`~plugins.sensors.simulated_laser.raycast` for several sensor origins at once,
    as loops (same arithmetic).

    Origin ``s`` tests the rows ``ids_all[id_starts[s]:id_starts[s + 1]]`` of ``static_seg``
    (its candidates) followed by all rows of ``extra_seg``; a static hit is its row index,
    extra row ``k`` is ``len(static_seg) + k``. ``origins`` is ``(S, 3)``: x, y, yaw;
    ``dirs_x``/``dirs_y`` ``(S, B)`` are the beam directions (cos/sin of angle + yaw, from
    numpy, so they are the reference's values). Pairs are visited in the reference's order
    (all segments unshifted, then all shifted by one turn when any interval wraps), so the
    ranges and the winning hit on ties are the reference's. Writes ``ranges``/``hits``
    ``(S, B)``.
    """
    n_extra = extra_seg.shape[0]
    n_static = static_seg.shape[0]
    n_beams = dirs_x.shape[1]
    n_circ = circles.shape[0]
    tau = 2.0 * math.pi
    most = 0
    for s in range(origins.shape[0]):
        most = max(most, id_starts[s + 1] - id_starts[s])
    lo = np.empty(most + n_extra)
    width = np.empty(most + n_extra)
    pxs = np.empty(most + n_extra)
    pys = np.empty(most + n_extra)
    exs = np.empty(most + n_extra)
    eys = np.empty(most + n_extra)
    seg_ids = np.empty(most + n_extra, dtype=np.int64)
    # With every beam within +-90 degrees of the heading, a segment lying wholly behind the
    # sensor (both ends more than 1 um behind it) can get no beam in its interval, and an
    # interval of a segment in front of it reaches the shifted pass only if it wraps
    # itself: leaving such segments out changes no pair, so no range and no hit.
    forward_only = (first >= -0.5 * math.pi - 1e-12
                    and first + step * (n_beams - 1) <= 0.5 * math.pi + 1e-12)
    for s in range(origins.shape[0]):
        ids = ids_all[id_starts[s]:id_starts[s + 1]]
        n_ids = ids.shape[0]
        ox = origins[s, 0]
        oy = origins[s, 1]
        yaw = origins[s, 2]
        hx = math.cos(yaw)
        hy = math.sin(yaw)
        wraps = False
        n_seg = 0
        for k in range(n_ids + n_extra):
            row = static_seg[ids[k]] if k < n_ids else extra_seg[k - n_ids]
            px = row[0] - ox
            py = row[1] - oy
            qx = row[2] - ox
            qy = row[3] - oy
            if forward_only and px * hx + py * hy < -1e-6 and qx * hx + qy * hy < -1e-6:
                continue
            a0 = math.atan2(py, px) - yaw
            sweep = math.atan2(px * qy - py * qx, px * qx + py * qy)
            low = a0 if sweep >= 0.0 else a0 + sweep
            low = (low + math.pi) % tau - math.pi
            w = abs(sweep)
            lo[n_seg] = low
            width[n_seg] = w
            pxs[n_seg] = px
            pys[n_seg] = py
            exs[n_seg] = qx - px
            eys[n_seg] = qy - py
            seg_ids[n_seg] = ids[k] if k < n_ids else n_static + (k - n_ids)
            n_seg += 1
            if low + w > math.pi:
                wraps = True
        best = ranges[s]
        hit = hits[s]
        for b in range(n_beams):
            best[b] = np.inf
            hit[b] = -1
        n_shifts = 2 if wraps else 1
        for h in range(n_shifts):
            shift = 0.0 if h == 0 else -tau
            for k in range(n_seg):
                i0, i1 = interval_beams(lo[k], width[k], shift, first, step, n_beams)
                if i1 < i0:
                    continue
                spx = pxs[k]
                spy = pys[k]
                ex = exs[k]
                ey = eys[k]
                seg_id = seg_ids[k]
                for b in range(i0, i1 + 1):
                    dx = dirs_x[s, b]
                    dy = dirs_y[s, b]
                    denom = dx * ey - dy * ex
                    if not abs(denom) > 1e-12:
                        continue
                    t = (spx * ey - spy * ex) / denom
                    u = (spx * dy - spy * dx) / denom
                    if u >= -1e-9 and u <= 1.0 + 1e-9 and t > 1e-6 and t <= best[b]:
                        best[b] = t
                        hit[b] = seg_id
        for b in range(n_beams):
            dx = dirs_x[s, b]
            dy = dirs_y[s, b]
            tc = np.inf
            jc = -1
            for j in range(n_circ):
                cx = circles[j, 0] - ox
                cy = circles[j, 1] - oy
                r = circles[j, 2]
                proj = dx * cx + dy * cy
                disc = proj * proj - (cx * cx + cy * cy - r * r)
                if disc >= 0.0:
                    t = proj - math.sqrt(disc)
                    if t > 1e-6 and t < tc:
                        tc = t
                        jc = j
            if tc < best[b]:
                best[b] = tc
                hit[b] = -2 - jc
            if best[b] > max_range_m:
                best[b] = np.inf
                hit[b] = -1
