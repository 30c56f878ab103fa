"""The ``size`` objective's inner loop compiled: the largest stand-off of the linkage joints.

A pure function of arrays.  Per design, the largest distance over the sweep's poses of any
linkage joint from the back line of the hand and finger, as
:func:`uhex.problem.objectives.standoff` and its ``size`` objective define it, with the same
operations in the same order, so the same bits (``tests/test_pareto.py`` holds it to the
numpy path): the hand's distance is the C library's ``hypot``, as ``np.hypot``'s is; a point
to a phalanx axis is :func:`uhex.model.clearance._point_segment_distance` by components; NaN
(a pose that does not close) propagates as numpy's maximum, clip and minimum propagate it, and
is skipped as ``nanmax`` skips it.  The numpy path allocates a dozen (designs, poses, joints)
temporaries; this loop none.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

_OPTS = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")


@njit(**_OPTS)
def _to_segment(px, py, ax, ay, bx, by):
    """Distance of the point (px, py) from the segment a–b."""
    abx = bx - ax
    aby = by - ay
    den = abx * abx + aby * aby
    if not den > 1e-300 and den == den:   # np.maximum(den, 1e-300), NaN kept
        den = 1e-300
    t = ((px - ax) * abx + (py - ay) * aby) / den
    if t < 0.0:                           # np.clip(t, 0, 1), NaN kept
        t = 0.0
    elif t > 1.0:
        t = 1.0
    dx = px - (ax + t * abx)
    dy = py - (ay + t * aby)
    return math.sqrt(dx * dx + dy * dy)


@njit(**_OPTS)
def worst_standoff(joints, M, P, T):
    """Per design: the largest stand-off of ``joints`` (N, poses, J, 2) from the back line
    through the finger's M, P, T (N, poses, 2); NaN where no pose gives a finite one."""
    n, n_poses, n_joints = joints.shape[0], joints.shape[1], joints.shape[2]
    out = np.empty(n)
    for i in range(n):
        worst = -np.inf
        for k in range(n_poses):
            mx, my, pxk, pyk, tx, ty = M[i, k, 0], M[i, k, 1], P[i, k, 0], P[i, k, 1], T[i, k, 0], T[i, k, 1]
            for j in range(n_joints):
                x, y = joints[i, k, j, 0], joints[i, k, j, 1]
                hand = math.hypot(x if (x > 0.0 or x != x) else 0.0, y)
                prox = _to_segment(x, y, mx, my, pxk, pyk)
                mid = _to_segment(x, y, pxk, pyk, tx, ty)
                if hand != hand or prox != prox or mid != mid:
                    continue                  # NaN: this pose does not close
                d = min(hand, min(prox, mid))
                if d > worst:
                    worst = d
        out[i] = worst if math.isfinite(worst) else np.nan
    return out
