"""ROCO's O(n) kernels, compiled with numba (the hot path of :mod:`plugins.features.roco`).

Why numba: at 361 points per scan the arithmetic of one ROCO pass is a few microseconds,
but a numpy formulation needs some 900 array calls per scan (masks, ``ufunc.at``, medians,
histograms per pass and per landmark run) at ~1 us of per-call overhead each, which caps
pure-numpy ROCO near 1,400 scans/s. These kernels run the paper's loops over the points
directly (one pass to fill the two lists, one histogram, one sweep per run), so a whole scan
costs a few tens of microseconds. They are compiled once with ``cache=True`` (the cache sits
beside this file in ``__pycache__``); :func:`warm_up` compiles them eagerly, outside any
timed region.

The kernels mirror the numpy reference step by step (the docstrings name the step of
:mod:`plugins.features.roco` or :mod:`plugins.features.roco_landmarks` they implement);
scalar parameters travel in one float64 vector (indices ``P_*``) to keep the call cheap.

At this size an allocation (~0.1 us) costs more than most loops that use it: :func:`solve`
allocates one workspace per call (:func:`_pass_workspace`, sized for the scan's reach) and
every pass works in views of it, the landmarks carve theirs from one array per type, and
medians select in place (:func:`_median_inplace`) instead of copying. Loops over the points
are branch-free where the branch is unpredictable (noise at a tolerance) and keep data-
dependent stores out of loops that can vectorise (the seed's divisions and square roots).
Per-call workspaces keep the kernels re-entrant (no state shared between threads).

Status codes of :func:`solve` and :func:`features_kernel` (``0`` = a corridor): see
:data:`REASONS`. :func:`features_packed` (:func:`features_kernel` with its parameter
vectors packed into one) is the one entry point ROCO calls per scan.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from plugins.features.roco_layout import (  # the kernels' constants, shared with callers
    H_KEEP_X,
    H_KEEP_Y,
    H_LEFT,
    H_N_LANDMARKS,
    H_N_OBSTACLES,
    H_NAV,
    H_QUALITY,
    H_RIGHT,
    H_STATUS,
    H_VALUE,
    H_WALL,
    H_WIDTH,
    K_BRANCH,
    K_DOOR,
    K_END,
    K_EXTINGUISHER,
    K_NICHE,
    K_PROTRUSION,
    L_ATTACH_GAP,
    L_BRANCH_DEPTH,
    L_BRANCH_MIN,
    L_DOOR_MAX,
    L_DOOR_MIN,
    L_EDGE_GAP,
    L_END_COVER,
    L_END_POINTS,
    L_EXT_MAX,
    L_FLATNESS,
    L_MAX_BUMP,
    L_MAX_SPACING,
    L_MIN_DEPTH,
    L_MIN_EXTENT,
    L_MIN_POINTS,
    L_MIN_SHARE,
    L_OCCLUSION,
    L_WANT,
    LM_COLS,
    N_HEAD,
    N_LPARAMS,
    N_OPARAMS,
    N_PARAMS,
    OB_COLS,
    P_BIN,
    P_CONVERGED,
    P_COVER_CAP,
    P_FIT,
    P_FIT_TOL,
    P_HI_Q,
    P_ITERATE,
    P_KEEP_DIST,
    P_KEEP_LEFT,
    P_LO_Q,
    P_MAX_ALONG,
    P_MAX_ITER,
    P_MAX_JUMP,
    P_MAX_ORIENT,
    P_MAX_W,
    P_MIN_BINS,
    P_MIN_POINTS,
    P_MIN_SPAN,
    P_MIN_SUPPORT,
    P_MIN_W,
    P_RES,
    P_SIDE_CAP,
    P_SUBBIN,
    P_TANGENT,
    P_TOL,
    P_TOL_Q,
    P_TOL_Q1,
    P_WALL_MARGIN,
    S_JUMP,
    S_ORIENT,
)

# tangent_seed: angles (deg) this close to a histogram cell edge take libm's atan.
_EXACT_DEG = 0.01



@njit(cache=True)
def _smooth_argmax(hist: np.ndarray, tol_q: int) -> int:
    """Index of the largest sum over ``[i - tol_q, i + tol_q]`` (first on ties).

    Only the span of non-empty cells (widened by ``tol_q``) can hold the maximum, so the
    running window sum starts and stops there (:func:`_smooth_argmax_in`).
    """
    n = hist.size
    first = -1
    last = -1
    for i in range(n):
        if hist[i] != 0.0:
            if first < 0:
                first = i
            last = i
    return _smooth_argmax_in(hist, tol_q, first, last)


@njit(cache=True)
def _smooth_argmax_in(hist: np.ndarray, tol_q: int, first: int, last: int) -> int:
    """:func:`_smooth_argmax` when the first and last non-empty cells are known (-1: none)."""
    n = hist.size
    if first < 0:
        return 0
    lo = max(first - tol_q, 0)
    hi = min(last + tol_q, n - 1)
    s = 0.0
    for j in range(max(lo - tol_q, 0), min(lo + tol_q + 1, n)):
        s += hist[j]
    best = s
    arg = lo
    for i in range(lo + 1, hi + 1):
        if i + tol_q < n:
            s += hist[i + tol_q]
        if i - tol_q - 1 >= 0:
            s -= hist[i - tol_q - 1]
        if s > best:
            best = s
            arg = i
    return arg


@njit(cache=True)
def _atan_ratio_deg(b, a):  # noqa: ANN001, ANN202 - numba kernel
    """``degrees(atan(b / a))`` for ``a > 0`` within 1e-3 deg: a polynomial, one division.

    The polynomial (Abramowitz & Stegun 4.4.49, error < 1.2e-5 rad) works on
    ``min(|b|, a) / max(|b|, a)`` in [0, 1], reflected beyond 45 deg. Branch-free (selects
    only): step directions are random near the robot, so a branch on the octant would be
    mispredicted half the time.
    """
    ab = abs(b)
    big = ab > a
    z = min(ab, a) / max(max(ab, a), 1e-300)
    z2 = z * z
    p = z * (0.9998660 + z2 * (-0.3302995 + z2 * (0.1801410 + z2 * (-0.0851330
                                                                    + z2 * 0.0208351))))
    r = 0.5 * math.pi - p if big else p
    return math.degrees(-r if b < 0.0 else r)


@njit(cache=True)
def tangent_seed(x: np.ndarray, y: np.ndarray, seed: float, min_points: int,
                 max_orient: float) -> float:
    """``RocoExtractor._tangent_seed``: the length-weighted mode of neighbour-step directions.

    Each step is turned by ``-seed`` and folded to point forward (an undirected line), so
    its angle is one ``atan`` of the slope, taken only for steps within ``max_orient``.

    The result is that of libm's ``atan`` for every step, with ~7x fewer calls: a step's
    histogram cell comes from :func:`_atan_ratio_deg` unless its angle lies within
    ``_EXACT_DEG`` of a cell edge or of the limit (then from libm), and only the steps whose
    polynomial angle lies within ``2.5 + _EXACT_DEG`` deg of the peak (~10 % of them) need
    the exact angle for the weighted mean (the others cannot be within 2.5 deg of it).
    """
    n = x.size
    limit = math.degrees(max_orient)
    tan_max = math.tan(max_orient) if max_orient < math.pi / 2.0 else np.inf
    nh = int(2 * limit) + 1
    m_cap = max(n - 1, 0)
    ws = np.empty(5 * m_cap + nh + 1)  # one work array, carved into views
    aa = ws[:m_cap]
    bb = ws[m_cap:2 * m_cap]
    w = ws[2 * m_cap:3 * m_cap]
    dd = ws[3 * m_cap:4 * m_cap]  # each step's angle (polynomial, exact near edges)
    s2 = ws[4 * m_cap:5 * m_cap]
    hist = ws[5 * m_cap:]  # the last cell takes what falls outside (no branch)
    hist[:] = 0.0
    c = math.cos(seed)
    s = math.sin(seed)
    for i in range(n - 1):
        # No branch, no data-dependent store: this loop vectorises (the divisions and
        # square roots are most of the seed's arithmetic).
        dx = x[i + 1] - x[i]
        dy = y[i + 1] - y[i]
        a = dx * c + dy * s
        b = dy * c - dx * s
        flip = a < 0.0
        a = -a if flip else a
        b = -b if flip else b
        step2 = dx * dx + dy * dy
        s2[i] = step2
        w[i] = math.sqrt(step2)
        aa[i] = a
        bb[i] = b
        dd[i] = _atan_ratio_deg(b, a) if a > 0.0 else 90.0
    n_ok = 0
    m = 0
    shift = limit + 0.5
    for i in range(n - 1):
        # Branch-free: unconditional stores (compacting in place: m <= i), the counters
        # advance only for steps kept.
        step2 = s2[i]
        a = aa[i]
        b = bb[i]
        d = dd[i]
        step = w[i]
        ok = (step2 > 0.005 * 0.005) & (step2 < 0.3 * 0.3)
        n_ok += 1 if ok else 0
        pos = d + shift
        frac = pos - math.floor(pos)
        if (frac < _EXACT_DEG or frac > 1.0 - _EXACT_DEG
                or abs(abs(d) - limit) < _EXACT_DEG) and a > 0.0:
            d = math.degrees(math.atan(b / a))  # near an edge: the exact angle decides
        keep = ok & (abs(b) <= tan_max * a) & (abs(d) <= limit)
        cell = int(math.floor(d + limit + 0.5)) if keep else 0
        aa[m] = a
        bb[m] = b
        w[m] = step
        dd[m] = d
        m += 1 if keep else 0
        hist[cell if 0 <= cell < nh else nh] += step if keep else 0.0
    if n_ok < min_points or m == 0:
        return seed
    arg = _smooth_argmax(hist[:nh], 2)
    peak = arg - limit
    sw = 0.0
    sd = 0.0
    window = 2.5 + _EXACT_DEG  # the polynomial angle is within 1e-3 deg of libm's
    for j in range(m):
        # Only a step whose angle may lie within 2.5 deg of the peak needs libm's angle.
        if abs(dd[j] - peak) <= window:
            d = math.degrees(math.atan(bb[j] / aa[j]))
            if abs(d - peak) <= 2.5:
                sw += w[j]
                sd += w[j] * d
    if sw <= 0.0:
        return seed
    return seed + math.radians(sd / sw)


@njit(cache=True)
def _side_offset(lst: np.ndarray, positive: bool, res: float, tol_q: int,
                 min_bins: int, cap_bins: float, qs: np.ndarray, work: np.ndarray) -> float:
    """The offset of one list that runs furthest along the corridor (``nan``: too few bins).

    Each entry votes with the stretch of corridor it stands for (half the distance to the
    neighbouring entries, in bins, at most ``cap_bins``), not one vote per bin: near the robot
    every bin is filled, far ahead at grazing angles only a few, so counting bins would let a
    1.8 m niche close by outvote 5 m of wall further on. ``qs`` (``lst.size`` entries) and
    ``work`` are work arrays (the vote histogram is allocated when it does not fit ``work``).
    """
    nb = lst.size
    cnt = 0
    qmax = 0
    qmin = 1 << 62
    # qs: the quantised offset of each entry, -1: not this side
    for i in range(nb):
        a = lst[i]
        qs[i] = -1
        if np.isfinite(a) and ((a > 0.0) if positive else (a < 0.0)):
            cnt += 1
            q = int(np.rint(abs(a) * (1.0 / res)))
            qs[i] = q
            qmax = max(qmax, q)
            qmin = min(qmin, q)
    if cnt < min_bins:
        return np.nan
    hist = work[:qmax + 1] if qmax + 1 <= work.size else np.empty(qmax + 1)
    hist[:] = 0.0
    prev = -1
    prev_q = 0
    prev_gap = 1.0
    for i in range(nb + 1):
        if i < nb and qs[i] < 0:
            continue
        gap = float(i - prev) if prev >= 0 and i < nb else 1.0
        if prev >= 0:
            hist[prev_q] += min(0.5 * (prev_gap + gap), cap_bins)
        if i < nb:
            prev = i
            prev_q = qs[i]
            prev_gap = gap
    arg = _smooth_argmax_in(hist, tol_q, qmin, qmax)  # every vote is > 0
    sw = 0.0
    sq = 0.0
    for q in range(max(arg - tol_q, 0), min(arg + tol_q + 1, hist.size)):
        sw += hist[q]
        sq += hist[q] * q
    off = (sq / sw if sw > 0.0 else float(arg)) * res  # the centre of the votes in the window
    return off if positive else -off


@njit(cache=True)
def _median_of(values: np.ndarray, n: int) -> float:
    return float(np.median(values[:n]))


@njit(cache=True)
def _median_inplace(values: np.ndarray, n: int) -> float:
    """``np.median(values[:n])`` without its copy, reordering ``values[:n]`` (``n`` > 0, no nan).

    The median is an order statistic, so the value is bit for bit numpy's (numba's median
    selects the same one or two middle values and takes ``(a + b) / 2``).
    """
    h = n >> 1
    lo = 0
    hi = n - 1
    while lo < hi:  # Wirth's selection: values[h] becomes the h-th smallest
        x = values[h]
        i = lo
        j = hi
        while i <= j:
            while values[i] < x:
                i += 1
            while x < values[j]:
                j -= 1
            if i <= j:
                t = values[i]
                values[i] = values[j]
                values[j] = t
                i += 1
                j -= 1
        if j < h:
            lo = i
        if h < i:
            hi = j
    if n & 1:
        return values[h]
    below = values[0]  # the (h-1)-th smallest: the largest of values[:h]
    for i in range(1, h):
        below = max(below, values[i])
    return (below + values[h]) / 2


@njit(cache=True)
def _pass_workspace(n, nb, n_side, nh):  # noqa: ANN001, ANN202 - numba kernel
    """The float, int and bool work arrays of :func:`_one_pass` for ``n`` points, ``nb`` bins.

    ``n_side`` cells for a side's offset votes, ``nh`` for the width histogram.
    """
    fw = np.empty(2 * n + 7 * nb + nh + n_side)
    iw = np.empty(n + 3 * nb, dtype=np.intp)
    bw = np.empty(2 * nb, dtype=np.bool_)
    return fw, iw, bw


@njit(cache=True)
def _one_pass(x, y, theta, prm, fw, iw, bw, n_side):  # noqa: ANN001, ANN202 - numba kernel
    """``RocoExtractor._pass``: the two lists, Gb, the matching bins, slope and offsets.

    ``fw``/``iw``/``bw`` (:func:`_pass_workspace`) hold every array of the pass, carved into
    views; the arrays returned are views into them (valid until the next pass). Work
    arrays too small for this pass's bins are replaced by new ones.
    """
    bin_m = prm[P_BIN]
    res = prm[P_RES]
    tol = prm[P_TOL]
    min_w = prm[P_MIN_W]
    max_w = prm[P_MAX_W]
    min_bins = int(prm[P_MIN_BINS])
    min_span = prm[P_MIN_SPAN]
    subbin = prm[P_SUBBIN] > 0.0
    fit = prm[P_FIT] > 0.0
    tangent = prm[P_TANGENT] > 0.0
    lo_q = int(prm[P_LO_Q])
    hi_q = int(prm[P_HI_Q])
    tol_q = int(prm[P_TOL_Q])
    n = x.size
    c = math.cos(theta)
    s = math.sin(theta)
    u = fw[:n]
    v = fw[n:2 * n]
    # Branch-free loops (max/min, not if): which list entry a point sets is data-dependent
    # and mispredicted branches cost more than the arithmetic at this size. The rotation
    # has a loop of its own (no floating-point reduction in it: it vectorises).
    for i in range(n):
        u[i] = x[i] * c + y[i] * s
        v[i] = y[i] * c - x[i] * s
    umin = np.inf
    for i in range(n):
        umin = min(umin, u[i])
    u0 = math.floor(umin / bin_m) * bin_m
    inv = 1.0 / bin_m
    k = iw[:n]
    nb = 0
    for i in range(n):
        ki = int((u[i] - u0) * inv)
        k[i] = ki
        nb = max(nb, ki + 1)
    nh = hi_q - lo_q + 1
    if fw.size < 2 * n + 7 * nb + nh + n_side or iw.size < n + 3 * nb or bw.size < 2 * nb:
        fw2, iw2, bw2 = _pass_workspace(n, nb, n_side, nh)
        fw2[:2 * n] = fw[:2 * n]
        iw2[:n] = iw[:n]
        fw, iw, bw = fw2, iw2, bw2
        u = fw[:n]
        v = fw[n:2 * n]
        k = iw[:n]
    o = 2 * n
    left = fw[o:o + nb]
    right = fw[o + nb:o + 2 * nb]
    diff = fw[o + 2 * nb:o + 3 * nb]
    ub_left = fw[o + 3 * nb:o + 4 * nb]
    ub_right = fw[o + 4 * nb:o + 5 * nb]
    ol = fw[o + 5 * nb:o + 6 * nb]
    orr = fw[o + 6 * nb:o + 7 * nb]
    hist_ws = fw[o + 7 * nb:o + 7 * nb + nh]
    side_ws = fw[o + 7 * nb + nh:]
    qd = iw[n:n + nb]  # each bin's cell, no_q: not a usable difference
    hits = iw[n + nb:n + 2 * nb]
    qs = iw[n + 2 * nb:n + 3 * nb]
    match = bw[:nb]
    both = bw[nb:2 * nb]
    left[:] = -np.inf
    right[:] = np.inf
    for i in range(n):
        ki = k[i]
        vi = v[i]
        left[ki] = max(left[ki], vi)
        right[ki] = min(right[ki], vi)
    for b in range(nb):
        diff[b] = left[b] - right[b]
        ub_left[b] = u0 + (b + 0.5) * bin_m
        ub_right[b] = ub_left[b]
    match[:] = False
    empty = (1, 0.0, u, v, k, left, right, ub_left, ub_right, match, 0, 0, 0.0, 0.0, 0.0, 0.0)
    # The frequency distribution of the differences; its mode (within the tolerance) is Gb.
    n_usable = 0
    no_q = -(1 << 62)
    for b in range(nb):
        d = diff[b]
        qd[b] = no_q
        if d >= min_w and d <= max_w:
            n_usable += 1
            q = int(np.rint(d * (1.0 / res))) - lo_q
            qd[b] = q
            if q + 1 > nh:
                nh = q + 1
    if n_usable < min_bins:
        return empty
    hist = hist_ws[:nh] if nh <= hist_ws.size else np.empty(nh)
    hist[:] = 0.0
    first = nh
    last = -1
    for b in range(nb):
        q = qd[b]
        if q != no_q:
            hist[q] += 1.0
            cell = q if q >= 0 else q + nh  # where a negative index lands
            first = min(first, cell)
            last = max(last, cell)
    mode = _smooth_argmax_in(hist, tol_q, first, last) if tol_q > 0 else int(np.argmax(hist))
    gb = (mode + lo_q) * res
    n_match = 0
    for b in range(nb):
        if qd[b] != no_q and abs(diff[b] - gb) <= tol + 0.5 * res:
            match[b] = True
            n_match += 1
    cl = np.nan
    cr = np.nan
    if fit:
        # Each list at its own wall's most frequent offset: a door or niche moves one list
        # entry only, so per side the plain wall is the offset that runs furthest. Where the
        # two give another width than Gb (a recess on one side and bumps on the other), the
        # bins where both lists sit at them are the matching bins.
        tol_q1 = int(prm[P_TOL_Q1])
        cap = prm[P_SIDE_CAP] / bin_m
        cl = _side_offset(left, True, res, tol_q1, min_bins, cap, qs, side_ws)
        cr = _side_offset(right, False, res, tol_q1, min_bins, cap, qs, side_ws)
        if np.isfinite(cl) and np.isfinite(cr):
            width = cl - cr
            if not (abs(width - gb) <= tol or not (min_w <= width <= max_w)):
                both[:] = False
                n_both = 0
                for b in range(nb):
                    if (abs(left[b] - cl) <= tol and abs(right[b] - cr) <= tol
                            and abs(diff[b] - width) <= tol):
                        both[b] = True
                        n_both += 1
                if n_both >= min_bins and n_both >= 0.5 * n_match:
                    match = both
                    n_match = n_both
    if n_match < min_bins:
        return (2, 0.0, u, v, k, left, right, ub_left, ub_right, match, 0, 0, 0.0, 0.0,
                0.0, 0.0)
    if n_match < prm[P_MIN_SUPPORT] * n_usable:
        return (3, 0.0, u, v, k, left, right, ub_left, ub_right, match, 0, 0, 0.0, 0.0,
                0.0, 0.0)
    j = 0
    for b in range(nb):
        if match[b]:
            hits[j] = b
            j += 1
    kmin = hits[0]
    kmax = hits[n_match - 1]
    if subbin:
        for i in range(n):
            ki = k[i]
            ui = u[i]
            vi = v[i]
            ub_left[ki] = ui if vi == left[ki] else ub_left[ki]
            ub_right[ki] = ui if vi == right[ki] else ub_right[ki]
    span = max(ub_left[kmax] - ub_left[kmin], ub_right[kmax] - ub_right[kmin])
    if span < min_span and fit and np.isfinite(cl) and np.isfinite(cr):
        # Far ahead at grazing angles a bin holds the points of one wall only, and a recess
        # or a bump beside the robot takes the bins where both lists are filled: the span
        # where each list sits on its own wall's offset (both walls seen) is the corridor.
        k_lo, k_hi = _one_sided_span(left, right, ub_left, ub_right, cl, cr, tol, min_w,
                                     max_w, min_bins, min_span)
        if k_lo >= 0:
            return (0, 0.0, u, v, k, left, right, ub_left, ub_right, match, k_lo, k_hi,
                    cl - cr, 0.0, cl, cr)
    if span < min_span:
        return (4, span, u, v, k, left, right, ub_left, ub_right, match, 0, 0, 0.0, 0.0,
                0.0, 0.0)
    dl = ub_left[kmax] - ub_left[kmin]
    dr = ub_right[kmax] - ub_right[kmin]
    slope_left = (left[kmax] - left[kmin]) / (dl if dl != 0.0 else bin_m)
    slope_right = (right[kmax] - right[kmin]) / (dr if dr != 0.0 else bin_m)
    slope = 0.5 * (slope_left + slope_right)
    if fit and tangent:
        slope = 0.0  # trust the seeded frame; the least-squares fit measures the rest
    elif fit and n_match >= 8:
        q = n_match // 4
        ua = np.empty(q)
        ubb = np.empty(q)
        ma = np.empty(q)
        mb = np.empty(q)
        for i in range(q):
            a = hits[i]
            b = hits[n_match - q + i]
            ua[i] = 0.5 * (ub_left[a] + ub_right[a])
            ubb[i] = 0.5 * (ub_left[b] + ub_right[b])
            ma[i] = 0.5 * (left[a] + right[a])
            mb[i] = 0.5 * (left[b] + right[b])
        du = np.median(ubb) - np.median(ua)
        if du > 0.5 * min_span:
            slope = (np.median(mb) - np.median(ma)) / du
    if subbin:
        acc = 0.0
        for b in range(nb):
            if match[b]:
                acc += diff[b]
        width = acc / n_match
    else:
        width = gb
    width *= 1.0 / math.sqrt(1.0 + slope * slope)
    for i in range(n_match):
        b = hits[i]
        ol[i] = left[b] - slope * ub_left[b]
        orr[i] = right[b] - slope * ub_right[b]
    c_left = _median_inplace(ol, n_match)
    c_right = _median_inplace(orr, n_match)
    if not (c_left > 0.0 > c_right):
        return (5, 0.0, u, v, k, left, right, ub_left, ub_right, match, 0, 0, 0.0, 0.0,
                0.0, 0.0)
    return (0, 0.0, u, v, k, left, right, ub_left, ub_right, match, kmin, kmax, width, slope,
            c_left, c_right)


@njit(cache=True)
def _one_sided_span(left, right, ub_left, ub_right, cl, cr, tol, min_w, max_w, min_bins,
                    min_span):  # noqa: ANN001, ANN202 - numba kernel
    """The bins ``(k_lo, k_hi)`` between which both walls are seen, each list on its own.

    A bin supports the left wall when its ``wall_left`` entry lies within ``tol`` of
    ``cl`` (the right wall likewise with ``cr``); the span is the overlap of the two
    walls' supported stretches. ``(-1, -1)`` when the walls are not parallel within the
    width limits, a wall has fewer than ``min_bins`` supporting bins or the overlap is
    shorter than ``min_span``.
    """
    if not (cl > 0.0 > cr and min_w <= cl - cr <= max_w):
        return -1, -1
    nb = left.size
    n_l = 0
    n_r = 0
    l_lo = np.inf
    l_hi = -np.inf
    r_lo = np.inf
    r_hi = -np.inf
    for b in range(nb):
        if abs(left[b] - cl) <= tol:
            n_l += 1
            l_lo = min(l_lo, ub_left[b])
            l_hi = max(l_hi, ub_left[b])
        if abs(right[b] - cr) <= tol:
            n_r += 1
            r_lo = min(r_lo, ub_right[b])
            r_hi = max(r_hi, ub_right[b])
    lo = max(l_lo, r_lo)
    hi = min(l_hi, r_hi)
    if n_l < min_bins or n_r < min_bins or hi - lo < min_span:
        return -1, -1
    k_lo = -1
    k_hi = -1
    for b in range(nb):
        on_l = abs(left[b] - cl) <= tol and lo <= ub_left[b] <= hi
        on_r = abs(right[b] - cr) <= tol and lo <= ub_right[b] <= hi
        if on_l or on_r:
            if k_lo < 0:
                k_lo = b
            k_hi = b
    return k_lo, k_hi


@njit(cache=True)
def _refit(u, v, lo, hi, slope, c_left, c_right, tol, sup_l, sup_r, width, sel):  # noqa: ANN001, ANN202
    """``RocoExtractor._refit`` + ``_fit``: parallel-line least squares over the selection.

    ``sel`` (int8, ``u.size``) is a work array: each point's side, 0 = not selected.
    """
    nl = 0
    nr = 0
    sul = 0.0
    svl = 0.0
    sur = 0.0
    svr = 0.0
    n = u.size
    for i in range(n):
        sel[i] = 0
        if u[i] >= lo and u[i] <= hi:
            r = v[i] - slope * u[i]
            if abs(r - c_left) < tol:
                sel[i] = 1
                nl += 1
                sul += u[i]
                svl += v[i]
            elif abs(r - c_right) < tol:
                sel[i] = 2
                nr += 1
                sur += u[i]
                svr += v[i]
    if nl < 3 or nr < 3:
        return slope, c_left, c_right, 0.0, 0.0, width
    mul = sul / nl
    mvl = svl / nl
    mur = sur / nr
    mvr = svr / nr
    sxx = 0.0
    sxy = 0.0
    ul_lo = np.inf
    ul_hi = -np.inf
    ur_lo = np.inf
    ur_hi = -np.inf
    for i in range(n):
        if sel[i] == 1:
            du = u[i] - mul
            sxx += du * du
            sxy += du * (v[i] - mvl)
            ul_lo = min(ul_lo, u[i])
            ul_hi = max(ul_hi, u[i])
        elif sel[i] == 2:
            du = u[i] - mur
            sxx += du * du
            sxy += du * (v[i] - mvr)
            ur_lo = min(ur_lo, u[i])
            ur_hi = max(ur_hi, u[i])
    if sxx <= 1e-9:
        return slope, c_left, c_right, sup_l, sup_r, width
    s = sxy / sxx
    cl = mvl - s * mul
    cr = mvr - s * mur
    if not (cl > 0.0 > cr):
        return slope, c_left, c_right, sup_l, sup_r, width
    return s, cl, cr, ul_hi - ul_lo, ur_hi - ur_lo, (cl - cr) / math.sqrt(1.0 + s * s)


@njit(cache=True)
def _coverage_sides(u, r, c_l, alt_l, c_r, alt_r, tol, cap, mid):  # noqa: ANN001, ANN202
    """Lengths of corridor along which each side's points lie on its two candidate lines.

    Consecutive points on a line (in scan order) add their distance along the corridor, at
    most ``cap``: a wall seen far ahead at grazing angles counts as fully as one close by.
    All four lines in one pass over the points (a ``nan`` line covers nothing). Returns
    ``(left on c_l, left on alt_l, right on c_r, right on alt_r)``.
    """
    cov_l = 0.0
    cov_la = 0.0
    cov_r = 0.0
    cov_ra = 0.0
    prev_l = np.nan
    prev_la = np.nan
    prev_r = np.nan
    prev_ra = np.nan
    for i in range(u.size):
        ri = r[i]
        ui = u[i]
        if ri > mid:
            if abs(ri - c_l) < tol:
                if np.isfinite(prev_l):
                    cov_l += min(abs(ui - prev_l), cap)
                prev_l = ui
            if abs(ri - alt_l) < tol:
                if np.isfinite(prev_la):
                    cov_la += min(abs(ui - prev_la), cap)
                prev_la = ui
        else:
            if abs(ri - c_r) < tol:
                if np.isfinite(prev_r):
                    cov_r += min(abs(ui - prev_r), cap)
                prev_r = ui
            if abs(ri - alt_r) < tol:
                if np.isfinite(prev_ra):
                    cov_ra += min(abs(ui - prev_ra), cap)
                prev_ra = ui
    return cov_l, cov_la, cov_r, cov_ra


@njit(cache=True)
def _longest_wall(u, v, slope, c_left, c_right, prm, lp, work):  # noqa: ANN001, ANN202
    """Per side, the wall-parallel line the side's points cover furthest (``wall_check``).

    A list entry per bin lets a recess close by (a niche, filling every bin) outvote the wall
    far ahead (a few points per metre at grazing angles), and the fit then sits on the
    niche's back. Candidates are the most frequent offsets ``min_depth`` to ``max_bump``
    behind or in front of the fitted wall; one that covers more of the corridor than the
    fitted line (by the factor ``P_WALL_MARGIN``) is the wall. ``work`` is a float work
    array (allocated here when it is shorter than ``u.size`` plus two histograms).
    """
    tol = prm[P_FIT_TOL]
    res = prm[P_RES]
    cap = prm[P_COVER_CAP]
    margin = prm[P_WALL_MARGIN]
    min_depth = lp[L_MIN_DEPTH]
    max_bump = lp[L_MAX_BUMP]
    tol_q = int(prm[P_TOL_Q1])
    n = u.size
    nq = int(max_bump / res) + 1
    if work.size < n + 4 * nq + 2:
        work = np.empty(n + 4 * nq + 2)
    nh = 2 * nq + 1
    r = work[:n]
    for i in range(n):
        r[i] = v[i] - slope * u[i]
    mid = 0.5 * (c_left + c_right)
    # Both sides' offset histograms in one pass over the points.
    hist_l = work[n:n + nh]
    hist_r = work[n + nh:n + 2 * nh]
    hist_l[:] = 0.0
    hist_r[:] = 0.0
    for i in range(n):
        on_left = r[i] > mid
        dev = (r[i] - c_left) if on_left else -(r[i] - c_right)  # > 0: behind the wall
        if abs(dev) < min_depth or abs(dev) > max_bump:
            continue
        q = int(np.rint(dev / res)) + nq
        if on_left:
            hist_l[q] += 1.0
        else:
            hist_r[q] += 1.0
    alt_l = np.nan  # each side's candidate line (nan: none)
    alt_r = np.nan
    for side_left in (True, False):
        hist = hist_l if side_left else hist_r
        if hist.sum() < 3.0:
            continue
        c = c_left if side_left else c_right
        sign = 1.0 if side_left else -1.0
        arg = _smooth_argmax(hist, tol_q)
        sw = 0.0
        sq = 0.0
        for q in range(max(arg - tol_q, 0), min(arg + tol_q + 1, hist.size)):
            sw += hist[q]
            sq += hist[q] * (q - nq)
        c_alt = c + sign * (sq / sw) * res
        if side_left and not c_alt > 0.0 or not side_left and not c_alt < 0.0:
            continue
        if side_left:
            alt_l = c_alt
        else:
            alt_r = c_alt
    out_l = c_left
    out_r = c_right
    if alt_l == alt_l or alt_r == alt_r:
        here_l, there_l, here_r, there_r = _coverage_sides(u, r, c_left, alt_l, c_right,
                                                           alt_r, tol, cap, mid)
        if alt_l == alt_l and there_l > margin * here_l:
            out_l = alt_l
        if alt_r == alt_r and there_r > margin * here_r:
            out_r = alt_r
    return out_l, out_r


@njit(cache=True)
def solve(x_m, y_m, theta0, seeded, prm, lp):  # noqa: ANN001, ANN201 - numba kernel
    """Validation, the seed and ``RocoExtractor._iterate``: the final pass of one scan.

    Returns ``(status, value, theta, slope, width, c_left, c_right, kmin, kmax, u, v, k,
    left, right, ub_left, ub_right)``; ``status`` 0 is a corridor, else a key of
    :data:`REASONS` (``value`` fills its number).
    """
    n_all = x_m.size
    max_along = prm[P_MAX_ALONG]
    xy = np.empty(2 * n_all)
    x = xy[:n_all]
    y = xy[n_all:]
    n = 0
    for i in range(n_all):
        a = x_m[i]
        b = y_m[i]
        x[n] = a
        y[n] = b
        # abs(nan) < max_along is False, so this also drops nan (and inf): no branch.
        n += 1 if (abs(a) < max_along) & (abs(b) < max_along) else 0
    x = x[:n]
    y = y[:n]
    if n < int(prm[P_MIN_POINTS]):
        e = xy[:0]
        ek = np.empty(0, dtype=np.intp)
        return (7 if n == 0 else 8, float(n), 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0, e, e, ek, e, e,
                e, e)
    # One workspace for all passes: a pass spans at most 2 r_max + a bin along the corridor.
    r2 = 0.0
    for i in range(n):
        r2 = max(r2, x[i] * x[i] + y[i] * y[i])
    r_max = math.sqrt(r2)
    nb_cap = int((2.0 * r_max + 2.0 * prm[P_BIN]) / prm[P_BIN]) + 4
    n_side = int(r_max / prm[P_RES]) + 4
    fw, iw, bw = _pass_workspace(n, nb_cap, n_side, int(prm[P_HI_Q]) - int(prm[P_LO_Q]) + 1)
    e = fw[:0]  # the empty arrays of the "no corridor" returns
    ek = iw[:0]
    sel = np.empty(n, dtype=np.int8)  # the refits' selection
    lw = np.empty(n + 4 * (int(lp[L_MAX_BUMP] / prm[P_RES]) + 1) + 2)  # the wall check's
    theta = theta0
    if prm[P_TANGENT] > 0.0 and not seeded:
        theta = tangent_seed(x, y, theta, int(prm[P_MIN_POINTS]), prm[P_MAX_ORIENT])
    fit = prm[P_FIT] > 0.0
    rounds = max(int(prm[P_MAX_ITER]) if prm[P_ITERATE] > 0.0 else 1, 1)
    bin_m = prm[P_BIN]
    for i in range(rounds):
        (status, value, u, v, k, left, right, ub_left, ub_right, match, kmin, kmax, width,
         slope, c_left, c_right) = _one_pass(x, y, theta, prm, fw, iw, bw, n_side)
        if status != 0:
            return (status, value, theta, 0.0, 0.0, 0.0, 0.0, 0, 0, e, e, ek, e, e, e, e)
        if fit:
            lo = min(ub_left[kmin], ub_right[kmin]) - bin_m
            hi = max(ub_left[kmax], ub_right[kmax]) + bin_m
            sup_l = np.inf
            sup_r = np.inf
            for _ in range(2):
                slope, c_left, c_right, sup_l, sup_r, width = _refit(
                    u, v, lo, hi, slope, c_left, c_right, prm[P_FIT_TOL], sup_l, sup_r, width, sel
                )
            if prm[P_WALL_MARGIN] > 0.0:
                cl, cr = _longest_wall(u, v, slope, c_left, c_right, prm, lp, lw)
                if cl != c_left or cr != c_right:
                    c_left = cl
                    c_right = cr
                    # The matching span is now where the lists sit on the new walls.
                    tol = prm[P_FIT_TOL]
                    k_lo = -1
                    k_hi = -1
                    for b in range(left.size):
                        if (abs(left[b] - slope * ub_left[b] - cl) < tol
                                or abs(right[b] - slope * ub_right[b] - cr) < tol):
                            if k_lo < 0:
                                k_lo = b
                            k_hi = b
                    if k_lo >= 0:
                        kmin = k_lo
                        kmax = k_hi
                        lo = min(ub_left[kmin], ub_right[kmin]) - bin_m
                        hi = max(ub_left[kmax], ub_right[kmax]) + bin_m
                    for _ in range(2):
                        slope, c_left, c_right, sup_l, sup_r, width = _refit(
                            u, v, lo, hi, slope, c_left, c_right, prm[P_FIT_TOL], sup_l,
                            sup_r, width, sel,
                        )
            if min(sup_l, sup_r) < 0.5 * prm[P_MIN_SPAN]:
                return (6, 0.0, theta, 0.0, 0.0, 0.0, 0.0, 0, 0, e, e, ek, e, e, e, e)
        delta = math.atan(slope)
        if abs(delta) < prm[P_CONVERGED] or i == rounds - 1:
            return (0, 0.0, theta, slope, width, c_left, c_right, kmin, kmax, u, v, k, left,
                    right, ub_left, ub_right)
        theta = theta + delta
    return (1, 0.0, theta, 0.0, 0.0, 0.0, 0.0, 0, 0, e, e, ek, e, e, e, e)


@njit(cache=True)
def _classify(recess, extent, depth, lp):  # noqa: ANN001, ANN202 - numba kernel
    """``classify_recess`` / ``classify_bump`` of :mod:`plugins.features.corridor`."""
    if recess:
        if depth >= lp[L_BRANCH_DEPTH] and extent >= lp[L_BRANCH_MIN]:
            return K_BRANCH
        if lp[L_DOOR_MIN] <= extent <= lp[L_DOOR_MAX]:
            return K_DOOR
        return K_NICHE
    if extent <= lp[L_EXT_MAX]:
        return K_EXTINGUISHER
    return K_PROTRUSION


@njit(cache=True)
def landmarks(u, v, k, left, right, ub_left, ub_right, slope, c_left, c_right, lp):  # noqa: ANN001, ANN201
    """``find_landmarks``: records ``(kind, u, v, extent, side, depth)``, the end, bump points.

    ``side`` is 0 (none), 1 (left), 2 (right). Returns ``(records, until_u, bump_points)``.
    """
    n = u.size
    min_depth = lp[L_MIN_DEPTH]
    max_bump = lp[L_MAX_BUMP]
    edge_gap = lp[L_EDGE_GAP]
    want = lp[L_WANT] > 0.0
    out = np.empty((16, 6))
    n_out = 0
    nb = left.size
    # One workspace per call, carved into views (an allocation costs more than its use).
    fw = np.empty(8 * n + 2 * nb + 4)
    r_pt = fw[:n]  # the point's offset from the centre frame line: v - slope * u
    dev_l = fw[n:2 * n]
    dev_r = fw[2 * n:3 * n]
    buf = fw[3 * n:4 * n]
    wall_buf = fw[4 * n:5 * n]
    scratch = fw[5 * n:6 * n]
    vs = fw[6 * n:7 * n]
    us = fw[7 * n:8 * n]
    mid = 0.5 * (c_left + c_right)
    for i in range(n):
        r_pt[i] = v[i] - slope * u[i]
        dev_l[i] = r_pt[i] - c_left
        dev_r[i] = c_right - r_pt[i]
    until = np.inf
    # End of corridor: points across the corridor in neighbouring bins, without a wide gap.
    clear = max_bump
    band = (c_left - c_right) - 2.0 * clear
    n_in = 0
    for i in range(n):
        n_in += 1 if (dev_l[i] < -clear) & (dev_r[i] < -clear) else 0
    if band > 0.2 and n_in >= int(lp[L_END_POINTS]):
        vmax = fw[8 * n:8 * n + nb + 2]
        vmin = fw[8 * n + nb + 2:8 * n + 2 * nb + 4]
        vmax[:] = -np.inf
        vmin[:] = np.inf
        for i in range(n):
            if dev_l[i] < -clear and dev_r[i] < -clear:
                b = k[i] + 1
                vmax[b] = max(vmax[b], r_pt[i])
                vmin[b] = min(vmin[b], r_pt[i])
        tried = 0
        for kk in range(nb):
            if tried >= 3:
                break
            hi3 = max(max(vmax[kk], vmax[kk + 1]), vmax[kk + 2])
            lo3 = min(min(vmin[kk], vmin[kk + 1]), vmin[kk + 2])
            if not (hi3 - lo3 >= lp[L_END_COVER] * band):
                continue
            tried += 1
            m = 0
            for i in range(n):
                if dev_l[i] < -clear and dev_r[i] < -clear and abs(k[i] - kk) <= 1:
                    vs[m] = r_pt[i]
                    us[m] = u[i]
                    m += 1
            if m < int(lp[L_END_POINTS]):
                continue
            srt = vs[:m]
            srt.sort()
            gap = 0.0
            for j in range(m - 1):
                gap = max(gap, srt[j + 1] - srt[j])
            if gap > 0.3 * band:
                continue
            u_end = _median_inplace(us, m)
            n_beyond = 0
            for i in range(n):
                if (abs(dev_l[i]) < min_depth or abs(dev_r[i]) < min_depth) and (
                        u[i] > u_end + 0.5):
                    n_beyond += 1
            if n_beyond >= 3:
                continue  # the walls go on behind it: an obstacle, not the end
            until = u_end
            if want:
                out[n_out, 0] = K_END
                out[n_out, 1] = u_end
                out[n_out, 2] = mid + slope * u_end
                out[n_out, 3] = c_left - c_right
                out[n_out, 4] = 0
                out[n_out, 5] = 0.0
                n_out += 1
            break
    bw = np.zeros(2 * n, dtype=np.bool_)
    bump = bw[:n]
    if not want:
        return out[:n_out], until, bump
    pts = bw[n:]
    iw = np.empty(2 * n + 7 * nb + 1, dtype=np.intp)
    sel = iw[:n]  # the indices of the points in pts
    n_prev = 0
    # The points bucketed by bin (a counting sort), so a run visits only its own bins.
    bstart = iw[n:n + nb + 1]
    bstart[:] = 0
    for i in range(n):
        bstart[k[i] + 1] += 1
    for b in range(nb):
        bstart[b + 1] += bstart[b]
    order = iw[n + nb + 1:2 * n + nb + 1]
    fill = iw[2 * n + nb + 1:2 * n + 2 * nb + 1]
    fill[:] = bstart[:-1]
    for i in range(n):
        order[fill[k[i]]] = i
        fill[k[i]] += 1
    # Work arrays of the two sides (carved once; each side overwrites what it reads).
    o = 2 * n + 2 * nb + 1
    idx = iw[o:o + nb]
    lab = iw[o + nb:o + 2 * nb]
    run_of_bin = iw[o + 2 * nb:o + 3 * nb]
    starts = iw[o + 3 * nb:o + 4 * nb]
    ends = iw[o + 4 * nb:o + 5 * nb]
    for side in (1, 2):
        sign = 1.0 if side == 1 else -1.0
        lst = left if side == 1 else right
        ub = ub_left if side == 1 else ub_right
        c_wall = c_left if side == 1 else c_right
        dev_pts = dev_l if side == 1 else dev_r
        # The runs of bins behind (+1) or in front of (-1) this wall.
        # Branch-free (unconditional stores, the count advances for the bins kept).
        m = 0
        u_stop = until - 0.2
        for b in range(nb):
            d = sign * (lst[b] - (slope * ub[b] + c_wall))
            idx[m] = b
            lab[m] = 1 if d >= min_depth else (-1 if d <= -min_depth else 0)
            m += 1 if (d >= -max_bump) & (ub[b] < u_stop) & (abs(d) < np.inf) else 0
        if m < 2:
            continue
        # This side's wall points, sorted along the corridor (for the edges of the runs).
        n_wall = 0
        left_side = side == 1
        for i in range(n):
            wall_buf[n_wall] = u[i]
            n_wall += 1 if ((r_pt[i] > mid) == left_side) & (abs(dev_pts[i]) < min_depth) else 0
        wall_u = wall_buf[:n_wall]  # scanned once per run (a sort mispredicts more)
        for t in range(n_prev):
            pts[sel[t]] = False
        n_prev = 0
        run_of_bin[:] = -1
        n_runs = 0
        for j in range(m):
            if j == 0 or lab[j] != lab[j - 1] or ub[idx[j]] - ub[idx[j - 1]] > edge_gap:
                starts[n_runs] = j
                if n_runs > 0:
                    ends[n_runs - 1] = j
                n_runs += 1
            run_of_bin[idx[j]] = n_runs - 1
        ends[n_runs - 1] = m
        for r in range(n_runs):
            lb = lab[starts[r]]
            if lb == 0:
                continue
            k0 = idx[starts[r]] - 2
            k1 = idx[ends[r] - 1] + 2
            for t in range(n_prev):  # clear the previous run's points
                pts[sel[t]] = False
            n_prev = 0
            n_pts = 0
            n_run_around = 0
            first = np.inf
            last = -np.inf
            i_first = -1
            n_core = 0
            for b in range(max(k0, 0), min(k1, nb - 1) + 1):
                for t in range(bstart[b], bstart[b + 1]):
                    i = order[t]
                    on_side = (r_pt[i] > mid) if side == 1 else not (r_pt[i] > mid)
                    if not on_side:
                        continue
                    in_run = run_of_bin[b] == r
                    if in_run:
                        n_run_around += 1
                    dp = dev_pts[i]
                    ok = dp >= min_depth if lb == 1 else (dp <= -min_depth and dp >= -max_bump)
                    if ok:
                        pts[i] = True
                        sel[n_pts] = i
                        n_pts += 1
                        if u[i] < first or (u[i] == first and i < i_first):
                            first = u[i]
                            i_first = i
                        if u[i] > last:
                            last = u[i]
                        if in_run:
                            buf[n_core] = abs(dp)
                            n_core += 1
            n_prev = n_pts
            if n_pts > 0:
                # A point whose scan-order neighbours both lie outside the run's points is
                # range noise beside the landmark (2 sigma of 3 cm passes min_depth): it must
                # not stretch the landmark's edges.
                n_pts, first, last, i_first, n_core = _drop_isolated(
                    u, dev_pts, pts, sel, n_pts, run_of_bin, k, r, buf)
                n_prev = n_pts
            depth = _accept_run(u, r_pt, dev_pts, pts, sel, n_pts, n_run_around, first, last,
                                buf, n_core, lb, lp, scratch)
            if depth != depth:  # nan: rejected
                continue
            if lb == -1:
                for t in range(n_pts):
                    bump[sel[t]] = True
            c_abs = abs(c_wall)
            # The wall points of this side just before and after the run.
            reach = edge_gap if lb == 1 else 3.0 * edge_gap
            n_before, before, n_after, after_min = _wall_around(wall_u, first, last,
                                                                edge_gap, reach)
            ahead = first + last > 0.0  # the robot sees it from before (else from beyond)
            if lb == 1:
                if n_before == 0 or n_after == 0:
                    continue  # an edge is out of sight: no reliable position
                if lp[L_OCCLUSION] > 0.0 and _edge_occluded(i_first, pts, dev_pts, min_depth):
                    continue  # its near edge hides behind a bump: no reliable position
                if lp[L_OCCLUSION] > 0.0 and _back_extent(u, dev_pts, sel, n_pts) < lp[
                        L_MIN_EXTENT]:
                    continue  # only a jamb in sight (the back is in its shadow): not placed
                v_first = abs(r_pt[i_first])
                shadow = first * c_abs / v_first if v_first > 0 else first
                start = 0.5 * (before + min(shadow, first))
                end = last
                kind = _classify(True, end - start, depth, lp)
            else:
                if lp[L_OCCLUSION] > 0.0 and _front_extent(u, dev_pts, sel, n_pts) < lp[
                        L_MIN_EXTENT]:
                    continue  # only a side face in sight (the front is not): not placed
                # The far corner lies between the last bump point and the shadow edge it
                # casts on the wall behind it (seen from before: after it; from beyond: before).
                start = first
                end = last
                if ahead or lp[L_OCCLUSION] <= 0.0:
                    if n_after > 0 and c_abs > depth:
                        corner = after_min * (c_abs - depth) / c_abs
                        if corner > last:
                            end = 0.5 * (last + corner)
                elif np.isfinite(before) and c_abs > depth:
                    corner = before * (c_abs - depth) / c_abs
                    if corner < first:
                        start = 0.5 * (first + corner)
                kind = _classify(False, end - start, depth, lp)
            extent = end - start
            if extent < lp[L_MIN_EXTENT]:
                continue
            if n_out == out.shape[0]:
                grown = np.empty((2 * n_out, 6))
                grown[:n_out] = out
                out = grown
            centre = 0.5 * (start + end)
            out[n_out, 0] = kind
            out[n_out, 1] = centre
            out[n_out, 2] = c_wall + slope * centre
            out[n_out, 3] = extent
            out[n_out, 4] = side
            out[n_out, 5] = depth
            n_out += 1
    return out[:n_out], until, bump


@njit(cache=True)
def _wall_around(wall_u, first, last, edge_gap, reach):  # noqa: ANN001, ANN202
    """The wall points just before ``first`` and just after ``last`` (one branch-free pass).

    Returns ``(n_before, before, n_after, after_min)``: the count within ``edge_gap``
    before ``first``, the nearest one before it within ``reach`` (else ``-inf``), the count
    within ``reach`` after ``last`` and the nearest one after it (else ``inf``).
    """
    n_before = 0
    n_after = 0
    before = -np.inf
    after_min = np.inf
    lo_gap = first - edge_gap
    lo_reach = first - reach
    hi_reach = last + reach
    for j in range(wall_u.size):
        w = wall_u[j]
        n_before += 1 if (w > lo_gap) & (w < first) else 0
        before = max(before, w if (w > lo_reach) & (w < first) else -np.inf)
        inside = (w > last) & (w < hi_reach)
        n_after += 1 if inside else 0
        after_min = min(after_min, w if inside else np.inf)
    return n_before, before, n_after, after_min


@njit(cache=True)
def _drop_isolated(u, dev_pts, pts, sel, n_pts, run_of_bin, k, r, buf):  # noqa: ANN001, ANN202
    """Unmark the run's points with no scan-order neighbour in the run; recount the rest.

    Returns ``(n_pts, first, last, i_first, n_core)`` over the points kept (``sel`` and
    ``buf[:n_core]``, the depths of the kept points in the run's own bins, are rewritten).
    A run of one point keeps it (the acceptance tests reject it).
    """
    n = pts.size
    m = 0
    keep_first = np.inf
    keep_last = -np.inf
    i_first = -1
    n_core = 0
    for t in range(n_pts):
        i = sel[t]
        if not ((i > 0 and pts[i - 1]) or (i + 1 < n and pts[i + 1]) or n_pts == 1):
            # Unmarking an isolated point changes no other point's test: it has no
            # marked neighbour.
            pts[i] = False
            continue
        sel[m] = i
        m += 1
        if u[i] < keep_first or (u[i] == keep_first and i < i_first):
            keep_first = u[i]
            i_first = i
        if u[i] > keep_last:
            keep_last = u[i]
        if run_of_bin[k[i]] == r:
            buf[n_core] = abs(dev_pts[i])
            n_core += 1
    return m, keep_first, keep_last, i_first, n_core


@njit(cache=True)
def _accept_run(u, r_pt, dev_pts, pts, sel, n_pts, n_run_around, first, last, buf, n_core,
                lb, lp, scratch):  # noqa: ANN001, ANN202 - numba kernel
    """The tests a run's points must pass to be a landmark (``buf[:n_core]``: core depths).

    Enough points, most of the run's points off the wall, densely enough sampled to place
    it; a bump also needs a flat face and must hang on the wall. Returns the run's depth
    (the median of ``buf[:n_core]``, which is reordered; ``scratch`` takes the deviations),
    ``nan`` when the run is rejected.
    """
    if n_pts < int(lp[L_MIN_POINTS]):
        return np.nan
    if n_pts < lp[L_MIN_SHARE] * n_run_around:
        return np.nan  # a few noisy extremes, not a step in the wall
    if (last - first) > lp[L_MAX_SPACING] * (n_pts - 1):
        return np.nan  # too sparsely sampled to place it
    if n_core == 0:
        return np.nan
    depth = _median_inplace(buf, n_core)
    if lb == -1:
        for j in range(n_core):
            scratch[j] = abs(buf[j] - depth)
        if _median_inplace(scratch, n_core) > lp[L_FLATNESS]:
            return np.nan  # a round or ragged face: an obstacle by the wall, not a bump
        if _free_standing(u, r_pt, dev_pts, pts, sel, n_pts, lp[L_MAX_BUMP],
                          lp[L_ATTACH_GAP]):
            return np.nan  # its face runs on into the corridor: an object, not a bump
    return depth


@njit(cache=True)
def _back_extent(u, dev_pts, sel, n_sel):  # noqa: ANN001, ANN202 - numba kernel
    """Extent along the corridor of a recess's deepest points (within 5 cm of the deepest).

    A recess whose back lies wholly in the shadow of its near jamb shows only its far jamb:
    points at one ``u`` at every depth, so the extent of its deepest points is about zero.
    """
    deepest = -np.inf
    for t in range(n_sel):
        deepest = max(deepest, dev_pts[sel[t]])
    lo = np.inf
    hi = -np.inf
    for t in range(n_sel):
        i = sel[t]
        if dev_pts[i] >= deepest - 0.05:
            lo = min(lo, u[i])
            hi = max(hi, u[i])
    return hi - lo


@njit(cache=True)
def _front_extent(u, dev_pts, sel, n_sel):  # noqa: ANN001, ANN202 - numba kernel
    """Extent along the corridor of a bump's front (its points within 5 cm of the front)."""
    front = np.inf
    for t in range(n_sel):
        front = min(front, dev_pts[sel[t]])
    lo = np.inf
    hi = -np.inf
    for t in range(n_sel):
        i = sel[t]
        if dev_pts[i] <= front + 0.05:
            lo = min(lo, u[i])
            hi = max(hi, u[i])
    return hi - lo


@njit(cache=True)
def _edge_occluded(i_edge, pts, dev_pts, min_depth):  # noqa: ANN001, ANN202
    """Whether a scan-order neighbour of point ``i_edge`` (outside ``pts``) is in front of the wall.

    The first point seen behind a wall should follow a wall point; a point standing in the
    corridor there (a bump, a person) hides the true edge.
    """
    n = pts.size
    for j in (i_edge - 1, i_edge + 1):
        if 0 <= j < n and not pts[j] and dev_pts[j] <= -min_depth:
            return True
    return False


@njit(cache=True)
def _free_standing(u, r_pt, dev_pts, pts, sel, n_sel, max_bump, gap):  # noqa: ANN001, ANN202
    """Whether a bump's points continue, in scan order, into points deeper in the corridor.

    A protrusion or an extinguisher hangs on the wall: its scan-order neighbours are wall,
    jamb or its own face. A box or robot by the wall shows a face that runs on past
    ``max_bump`` into the corridor within ``gap`` of the bump's points.
    """
    n = u.size
    for t in range(n_sel):
        i = sel[t]
        for j in (i - 1, i + 1):
            if j < 0 or j >= n or pts[j]:
                continue
            if dev_pts[j] < -max_bump and math.hypot(u[j] - u[i], r_pt[j] - r_pt[i]) < gap:
                return True
    return False


@njit(cache=True)
def obstacles(u, w, skip, left_m, right_m, until_u, op):  # noqa: ANN001, ANN201
    """``find_obstacles`` over the points not in ``skip`` (``w``: offset from the walls' line).

    ``op``: margin, gap, min_points, person_max, robot_max. Returns rows ``(cu, cv, extent,
    class 0 person / 1 robot / 2 unknown, target_u, target_v, nearest)`` in the pass frame.
    """
    margin = op[0]
    gap = op[1]
    min_points = int(op[2])
    n = u.size
    puv = np.empty(2 * n)
    pu = puv[:n]
    pv = puv[n:]
    m = 0
    for i in range(n):
        if skip[i]:
            continue
        if w[i] < left_m - margin and w[i] > right_m + margin and u[i] > 0.05 and u[i] < until_u:
            pu[m] = u[i]
            pv[m] = w[i]
            m += 1
    out = np.empty((m // max(min_points, 1) + 1, 9))
    n_out = 0
    if m < min_points:
        return out[:0]
    a = 0
    for j in range(1, m + 1):
        if j < m and math.hypot(pu[j] - pu[j - 1], pv[j] - pv[j - 1]) <= gap:
            continue
        b = j  # cluster a .. b-1
        if b - a >= min_points:
            umin = np.inf
            umax = -np.inf
            vmin = np.inf
            vmax = -np.inf
            near = np.inf
            su = 0.0
            sv = 0.0
            for i in range(a, b):
                umin = min(umin, pu[i])
                umax = max(umax, pu[i])
                vmin = min(vmin, pv[i])
                vmax = max(vmax, pv[i])
                near = min(near, math.hypot(pu[i], pv[i]))
                su += pu[i]
                sv += pv[i]
            size = max(umax - umin, vmax - vmin)
            gap_left = left_m - vmax
            gap_right = vmin - right_m
            out[n_out, 0] = su / (b - a)
            out[n_out, 1] = sv / (b - a)
            out[n_out, 2] = math.hypot(pu[b - 1] - pu[a], pv[b - 1] - pv[a])
            out[n_out, 3] = 0.0 if size <= op[3] else (1.0 if size <= op[4] else 2.0)
            out[n_out, 4] = umin
            out[n_out, 5] = (
                (left_m + vmax) / 2.0 if gap_left >= gap_right else (right_m + vmin) / 2.0
            )
            out[n_out, 6] = near
            out[n_out, 7] = gap_right
            out[n_out, 8] = gap_left
            n_out += 1
        a = j
    return out[:n_out]


@njit(cache=True)
def _wrap_half(a):  # noqa: ANN001, ANN202 - numba kernel
    """An undirected line angle wrapped to (-pi/2, pi/2] (``corridor.wrap_half``)."""
    r = a - math.pi * np.rint(a / math.pi)
    if r <= -0.5 * math.pi:
        r += math.pi
    elif r > 0.5 * math.pi:
        r -= math.pi
    return r


@njit(cache=True)
def features_kernel(x_m, y_m, theta0, seeded, prm, lp, op, want):  # noqa: ANN001, ANN201
    """One whole ROCO scan in one compiled call, packed into one float64 vector.

    :func:`solve`, the orientation checks (``P_MAX_JUMP`` from a seeded ``theta0``, else
    ``P_MAX_ORIENT``), the corridor figures in the robot frame, then (``want`` > 0)
    :func:`landmarks` and :func:`obstacles` turned into the robot frame. The vector holds
    the header ``H_*`` (``H_STATUS`` 0 = a corridor, else a key of :data:`REASONS`;
    ``H_VALUE`` fills its number), then ``H_N_LANDMARKS`` rows of ``LM_COLS`` (kind, x, y,
    extent, side 0/1/2 = none/left/right, depth) and ``H_N_OBSTACLES`` rows of ``OB_COLS``
    (x, y, extent, class 0/1/2 = person/robot/unknown, alternate orientation, zone 0/1/2 =
    free/warning/protection). One array crosses back into Python, read with one ``tolist``.
    """
    (status, value, theta, slope, width, c_left, c_right, kmin, kmax, u, v, k, left, right,
     ub_left, ub_right) = solve(x_m, y_m, theta0, seeded, prm, lp)
    if status != 0:
        out = np.zeros(N_HEAD)
        out[H_STATUS] = status
        out[H_VALUE] = value
        return out
    wall = _wrap_half(theta + math.atan(slope))
    if seeded:
        jump = abs(_wrap_half(wall - theta0))
        if jump > prm[P_MAX_JUMP]:
            out = np.zeros(N_HEAD)
            out[H_STATUS] = S_JUMP
            out[H_VALUE] = math.degrees(jump)
            return out
    elif abs(wall) > prm[P_MAX_ORIENT]:
        out = np.zeros(N_HEAD)
        out[H_STATUS] = S_ORIENT
        out[H_VALUE] = math.degrees(wall)
        return out
    u_max = max(ub_left[kmax], ub_right[kmax])
    u_min = min(ub_left[kmin], ub_right[kmin])
    if want > 0:
        records, until, bump = landmarks(u, v, k, left, right, ub_left, ub_right, slope,
                                         c_left, c_right, lp)
        if op[5] > 0.0:
            w = np.empty(u.size)
            for i in range(u.size):
                w[i] = v[i] - slope * u[i]
            rows = obstacles(u, w, bump, c_left, c_right, until - 0.15, op)
        else:
            rows = np.empty((0, 9))
    else:
        records = np.empty((0, 6))
        rows = np.empty((0, 9))
    n_lm = records.shape[0]
    n_ob = rows.shape[0]
    out = np.empty(N_HEAD + LM_COLS * n_lm + OB_COLS * n_ob)
    c = math.cos(theta)
    s = math.sin(theta)
    cos_d = 1.0 / math.sqrt(1.0 + slope * slope)
    # The navigation point lies at y_max, in the frame of this pass (walls v = slope*u + c).
    centre_v = slope * u_max + 0.5 * (c_left + c_right)
    if prm[P_KEEP_LEFT] > 0.0:
        keep_v = slope * u_max + c_left - prm[P_KEEP_DIST] / cos_d
    else:
        keep_v = slope * u_max + c_right + prm[P_KEEP_DIST] / cos_d
    out[H_STATUS] = 0.0
    out[H_VALUE] = 0.0
    out[H_WIDTH] = width
    out[H_WALL] = wall
    out[H_NAV] = math.atan2(u_max * s + centre_v * c, u_max * c - centre_v * s)
    out[H_QUALITY] = u_max - u_min
    out[H_KEEP_X] = u_max * c - keep_v * s
    out[H_KEEP_Y] = u_max * s + keep_v * c
    out[H_RIGHT] = -c_right * cos_d
    out[H_LEFT] = c_left * cos_d
    out[H_N_LANDMARKS] = n_lm
    out[H_N_OBSTACLES] = n_ob
    j = N_HEAD
    for r in range(n_lm):
        lu = records[r, 1]
        lv = records[r, 2]
        out[j] = records[r, 0]
        out[j + 1] = lu * c - lv * s
        out[j + 2] = lu * s + lv * c
        out[j + 3] = records[r, 3]
        out[j + 4] = records[r, 4]
        out[j + 5] = records[r, 5]
        j += LM_COLS
    for r in range(n_ob):
        cu = rows[r, 0]
        cv = rows[r, 1]
        tu = rows[r, 4]
        tv = rows[r, 5]
        near = rows[r, 6]
        out[j] = cu * c - cv * s
        out[j + 1] = cu * s + cv * c
        out[j + 2] = rows[r, 2]
        out[j + 3] = rows[r, 3]
        out[j + 4] = math.atan2(tu * s + tv * c, tu * c - tv * s)
        out[j + 5] = 2.0 if near <= op[6] else (1.0 if near <= op[7] else 0.0)
        out[j + 6] = rows[r, 7]
        out[j + 7] = rows[r, 8]
        j += OB_COLS
    return out


@njit(cache=True)
def features_packed(x_m, y_m, theta0, seeded, params):  # noqa: ANN001, ANN201
    """:func:`features_kernel` with its parameters in one vector (fewer arguments to unbox).

    ``params`` = ``prm`` (``N_PARAMS``), ``lp`` (``N_LPARAMS``), ``op`` (``N_OPARAMS``),
    then ``want``; the parts are views, not copies.
    """
    prm = params[:N_PARAMS]
    lp = params[N_PARAMS:N_PARAMS + N_LPARAMS]
    op = params[N_PARAMS + N_LPARAMS:N_PARAMS + N_LPARAMS + N_OPARAMS]
    want = int(params[N_PARAMS + N_LPARAMS + N_OPARAMS])
    return features_kernel(x_m, y_m, theta0, seeded, prm, lp, op, want)


def warm_up() -> None:
    """Compile (or load from the cache) every kernel with the types ROCO calls them with."""
    from plugins.features.roco import RocoExtractor

    x = np.linspace(0.5, 8.0, 40)
    xs = np.concatenate([x, x])
    ys = np.concatenate([np.full(40, 1.0), np.full(40, -1.0)])
    RocoExtractor().extract_xy(xs, ys)
