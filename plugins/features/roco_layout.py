"""The data layout ROCO's kernels share with their callers: vector indices and status texts.

Indices into the kernels' parameter vectors (``P_*``, ``L_*``, the obstacle vector's length),
landmark kinds (``K_*``), the packed result's header (``H_*``) and row widths, and the
reasons of the status codes. Kept apart from :mod:`plugins.features.roco_jit` so that
importing ROCO (every command lists the plugins) does not import numba; the kernels are
imported on the first scan.
"""

from __future__ import annotations

# Indices into the parameter vector of solve().
P_BIN = 0
P_RES = 1
P_TOL = 2
P_MIN_W = 3
P_MAX_W = 4
P_MAX_ALONG = 5
P_MIN_POINTS = 6
P_MIN_BINS = 7
P_MIN_SPAN = 8
P_MIN_SUPPORT = 9
P_MAX_ORIENT = 10
P_TANGENT = 11
P_ITERATE = 12
P_MAX_ITER = 13
P_CONVERGED = 14
P_SUBBIN = 15
P_FIT = 16
P_FIT_TOL = 17
P_LO_Q = 18
P_HI_Q = 19
P_TOL_Q = 20
P_TOL_Q1 = 21
P_SIDE_CAP = 22
P_COVER_CAP = 23
P_WALL_MARGIN = 24
P_MAX_JUMP = 25
P_KEEP_LEFT = 26
P_KEEP_DIST = 27
N_PARAMS = 28

# Indices into the parameter vector of landmarks().
L_MIN_DEPTH = 0
L_DOOR_MIN = 1
L_DOOR_MAX = 2
L_BRANCH_DEPTH = 3
L_BRANCH_MIN = 4
L_EXT_MAX = 5
L_MAX_BUMP = 6
L_MIN_EXTENT = 7
L_EDGE_GAP = 8
L_MIN_POINTS = 9
L_MAX_SPACING = 10
L_MIN_SHARE = 11
L_FLATNESS = 12
L_END_POINTS = 13
L_END_COVER = 14
L_WANT = 15
L_ATTACH_GAP = 16
L_OCCLUSION = 17
N_LPARAMS = 18

# The obstacle parameter vector of obstacles() (see its docstring) has this length.
N_OPARAMS = 8

# Landmark kinds in the records of landmarks().
K_END = 0
K_DOOR = 1
K_NICHE = 2
K_BRANCH = 3
K_PROTRUSION = 4
K_EXTINGUISHER = 5

# The packed result of features_kernel(): header indices, then the landmark and obstacle rows.
H_STATUS = 0
H_VALUE = 1
H_WIDTH = 2
H_WALL = 3
H_NAV = 4
H_QUALITY = 5
H_KEEP_X = 6
H_KEEP_Y = 7
H_RIGHT = 8
H_LEFT = 9
H_N_LANDMARKS = 10
H_N_OBSTACLES = 11
N_HEAD = 12
LM_COLS = 6
OB_COLS = 8

# Status codes of features_kernel() beyond those of solve().
S_JUMP = 9
S_ORIENT = 10

REASONS = {
    1: "no parallel walls within range",
    2: "no parallel walls (too few bins at the corridor width)",
    3: "no dominant width (open area or room)",
    4: "y-span {:.2f} m too short",
    5: "robot is not between two walls",
    6: "the walls are not confirmed by their points (junction or room)",
    7: "no valid points",
    8: "too few valid points ({:.0f})",
    S_JUMP: "orientation jumped {:.0f} deg from the previous scan (junction or room)",
    S_ORIENT: "walls at {:.0f} deg to the heading (junction or room)",
}
