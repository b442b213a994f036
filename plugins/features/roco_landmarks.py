"""ROCO's landmarks: recesses, bumps and the end of the corridor from the wall lists.

Split from :mod:`plugins.features.roco` (which calls :func:`find_landmarks` on its final
pass). Positions are in the frame of the pass (``u`` along, ``v`` across, walls at
``v = slope * u + c``) and converted to the robot frame by
:func:`plugins.features.corridor.landmark`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from executive.datatypes import LandmarkType
from plugins.features.corridor import classify_bump, classify_recess, landmark

if TYPE_CHECKING:
    from plugins.features.roco import RocoOptions, _Pass


def find_landmarks(p: _Pass, o: RocoOptions) -> tuple[tuple, float]:
    """Landmarks of a ROCO pass and the ``u`` of the end wall (``inf`` if none).

    Runs of list entries behind a wall are recesses, in front of it bumps; their edges are
    refined at point level. Marks the points of accepted bumps in ``p.bump_points`` so that
    they are not taken for obstacles.
    """
    rules = o.landmark_rules
    out = []
    line_pts = p.slope * p.u
    dev_pts_l = p.v - line_pts - p.c_left  # > 0: behind the left wall
    dev_pts_r = p.c_right - (p.v - line_pts)  # > 0: behind the right wall
    mid = 0.5 * (p.c_left + p.c_right)
    side_l = (p.v - line_pts) > mid
    # End of corridor: many points across the corridor in one bin.
    until = math.inf
    # End of corridor: points across the corridor (clear of wall bumps) in neighbouring
    # bins, without a wide gap between them. The nearest such bin is the end (or an
    # unavoidable obstacle).
    clear = rules.max_bump_depth_m
    inside = (dev_pts_l < -clear) & (dev_pts_r < -clear)
    band = (p.c_left - p.c_right) - 2.0 * clear
    if band > 0.2 and int(np.count_nonzero(inside)) >= o.end_min_points:
        ki = p.k[inside]
        vi = p.v[inside] - line_pts[inside]
        nb = p.left.size
        vmax = np.full(nb + 2, -np.inf)
        vmin = np.full(nb + 2, np.inf)
        np.maximum.at(vmax, ki + 1, vi)
        np.minimum.at(vmin, ki + 1, vi)
        vmax3 = np.maximum(np.maximum(vmax[:-2], vmax[1:-1]), vmax[2:])
        vmin3 = np.minimum(np.minimum(vmin[:-2], vmin[1:-1]), vmin[2:])
        for kk in np.flatnonzero((vmax3 - vmin3) >= o.end_min_cover * band)[:3].tolist():
            near = np.abs(ki - kk) <= 1
            if int(np.count_nonzero(near)) < o.end_min_points:
                continue
            vs = np.sort(vi[near])
            if float(np.diff(vs).max()) > 0.3 * band:
                continue
            u_end = float(np.median(p.u[inside][near]))
            beyond = (np.abs(dev_pts_l) < rules.min_depth_m) | (
                np.abs(dev_pts_r) < rules.min_depth_m)
            if int(np.count_nonzero(beyond & (p.u > u_end + 0.5))) >= 3:
                continue  # the walls go on behind it: an obstacle, not the end
            until = u_end
            if o.landmarks:
                out.append(
                    landmark(
                        LandmarkType.END_OF_CORRIDOR, u_end, mid + p.slope * u_end,
                        p.c_left - p.c_right, theta=p.theta, side=None, depth_m=0.0,
                    )
                )
            break
    bump_pts = np.zeros(p.u.size, dtype=bool)
    p.bump_points = bump_pts
    if not o.landmarks:
        return (), until
    for side, lst, ub, c_wall, dev_pts, on_side in (
        ("left", p.left, p.ub_left, p.c_left, dev_pts_l, side_l),
        ("right", p.right, p.ub_right, p.c_right, dev_pts_r, ~side_l),
    ):
        sign = 1.0 if side == "left" else -1.0
        dev = sign * (lst - (p.slope * ub + c_wall))
        known = np.isfinite(dev) & (dev >= -rules.max_bump_depth_m) & (ub < until - 0.2)
        idx = np.flatnonzero(known)
        if idx.size < 2:
            continue
        dv = dev[idx]
        lab = np.where(dv >= rules.min_depth_m, 1, np.where(dv <= -rules.min_depth_m, -1, 0))
        ubk = ub[idx]
        brk = (np.diff(lab) != 0) | (np.diff(ubk) > o.edge_gap_m)
        starts = np.concatenate(([0], np.flatnonzero(brk) + 1))
        ends = np.concatenate((starts[1:], [idx.size]))
        run_lab = lab[starts]
        if not run_lab.any():
            continue
        run_of_bin = np.full(lst.size, -1, dtype=np.intp)
        run_of_bin[idx] = np.repeat(np.arange(starts.size), ends - starts)
        run_of_pt = np.where(on_side, run_of_bin[p.k], -1)
        wall_pts = on_side & (np.abs(dev_pts) < rules.min_depth_m)
        wall_u = p.u[wall_pts]
        for r, lb in enumerate(run_lab.tolist()):
            if lb == 0:
                continue
            in_run = run_of_pt == r
            # Points of the neighbouring bins too: the near face of a bump and the far
            # jamb of a recess share a bin with the wall, whose entry then wins the list.
            k0, k1 = int(idx[starts[r]]) - 2, int(idx[ends[r] - 1]) + 2
            around = on_side & (p.k >= k0) & (p.k <= k1)
            if lb == 1:
                pts = around & (dev_pts >= rules.min_depth_m)
            else:
                pts = around & (dev_pts <= -rules.min_depth_m) & (
                    dev_pts >= -rules.max_bump_depth_m)
            n_pts = int(np.count_nonzero(pts))
            if n_pts < o.landmark_min_points:
                continue
            if n_pts < o.landmark_min_share * int(np.count_nonzero(in_run & around)):
                continue  # a few noisy extremes, not a step in the wall
            pu = p.u[pts]
            first, last = float(pu.min()), float(pu.max())
            if (last - first) > o.landmark_max_spacing_m * (n_pts - 1):
                continue  # too sparsely sampled to place it
            core = pts & in_run
            if not core.any():
                continue
            devs = np.abs(dev_pts[core])
            depth = float(np.median(devs))
            if lb == -1 and float(np.median(np.abs(devs - depth))) > o.bump_flatness_m:
                continue  # a round or ragged face: an obstacle by the wall, not a bump
            if lb == -1:
                bump_pts |= pts
            c_abs = abs(c_wall)
            if lb == 1:
                before = wall_u[(wall_u < first) & (wall_u > first - o.edge_gap_m)]
                after = wall_u[(wall_u > last) & (wall_u < last + o.edge_gap_m)]
                if before.size == 0 or after.size == 0:
                    continue  # an edge is out of sight: no reliable position
                # The near corner lies between the last wall point and where the ray to
                # the first point behind the wall crosses the wall line; the far jamb
                # faces the robot, so its points mark the far edge.
                i_first = int(np.argmin(np.where(pts, p.u, np.inf)))
                v_first = abs(float(p.v[i_first] - line_pts[i_first]))
                shadow = first * c_abs / v_first if v_first > 0 else first
                start = 0.5 * (float(before.max()) + min(shadow, first))
                end = last
                kind = classify_recess(end - start, depth, rules)
            else:
                # The far corner lies between the last bump point and the shadow edge it
                # casts on the wall behind (the first wall point after, scaled back).
                start, end = first, last
                after = wall_u[(wall_u > last) & (wall_u < last + 3.0 * o.edge_gap_m)]
                if after.size and c_abs > depth:
                    corner = float(after.min()) * (c_abs - depth) / c_abs
                    if corner > last:
                        end = 0.5 * (last + corner)
                kind = classify_bump(end - start, depth, rules)
            extent = end - start
            if extent < rules.min_extent_m:
                continue
            centre = 0.5 * (start + end)
            out.append(
                landmark(
                    kind, centre, c_wall + p.slope * centre, extent, theta=p.theta,
                    side=side, depth_m=depth,
                )
            )
    return tuple(out), until
