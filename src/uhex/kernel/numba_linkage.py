"""The linkage's positions compiled: every point of the mechanism at every pose, no derivatives.

A pure function of arrays.  :func:`positions` places the points of
:func:`uhex.model.linkage.construct` (``derivatives=False``) for designs × poses with the same
operations in the same order, so the same values: the bits of the numpy path wherever numpy's
``sin``, ``cos`` and ``arctan2`` are the C library's, as numba's are (``tests/test_kernel.py``
checks which, and holds the two to the bits there and to 1e-12 everywhere).  A root's negative
argument gives a zero root and a positive deficit, a NaN one a NaN deficit, as
``sqrt_clamped`` gives them; a pose closes where all three deficits are 0.

The numpy path builds a few hundred (designs, poses) temporaries per call, about a millisecond
whatever the batch; what reads positions in an optimiser's loop (the ``size`` objective, the
transmission angles at the corners of the sweep) makes many small calls.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

_OPTS = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")

#: The points, in the order of the last axis but one of :func:`positions`' output.
POINTS = ("M", "P", "K", "O", "H", "I", "C", "B", "D", "J", "E", "F", "G", "A", "T")


def pose_table(poses: np.ndarray) -> np.ndarray:
    """(P, 4): cos φ1, sin φ1, cos φ2, sin φ2 of poses (P, 2) [rad], φ1 = −q_MCP, φ2 = −(q_MCP + q_PIP),
    by numpy as the numpy path computes them."""
    phi1, phi2 = -poses[:, 0], -(poses[:, 0] + poses[:, 1])
    return np.ascontiguousarray(np.stack([np.cos(phi1), np.sin(phi1), np.cos(phi2), np.sin(phi2)], axis=1))


@njit(**_OPTS)
def _root(x):
    """(√max(x, 0), √max(−x, 0)) as ``sqrt_clamped`` gives them (NaN: root 0, deficit NaN)."""
    root = math.sqrt(x) if x > 0 else 0.0
    if x != x:
        return root, x
    return root, math.sqrt(-x if -x > 0.0 else 0.0)


@njit(**_OPTS)
def positions(designs, tab, Lp, Lm, fixed, sigma, AH, out, closed):
    """Fill ``out`` (N, P, 15, 2) with the points of :data:`POINTS` and ``closed`` (N, P) with
    whether the pose closes.  ``designs`` (N, 9) in the model's order (BC, CD, DE, EF, FG, GH,
    BK, CI, EJ); ``tab``: :func:`pose_table`; ``Lp``, ``Lm`` (N,); ``fixed`` (3, 2): K, O, H;
    ``sigma`` (4,): the branch signs; ``AH``: the bell crank's actuator arm."""
    Kx, Ky, Ox, Oy, Hx, Hy = fixed[0, 0], fixed[0, 1], fixed[1, 0], fixed[1, 1], fixed[2, 0], fixed[2, 1]
    q_shift = sigma[3] * np.pi / 2.0
    for i in range(designs.shape[0]):
        BC, CD, DE, EF, FG, GH, BK, CI, EJ = (designs[i, 0], designs[i, 1], designs[i, 2], designs[i, 3],
                                              designs[i, 4], designs[i, 5], designs[i, 6], designs[i, 7],
                                              designs[i, 8])
        lp, lm = Lp[i], Lm[i]
        rho2 = DE * DE + EJ * EJ
        tilt = math.atan2(-EJ, DE)
        for k in range(tab.shape[0]):
            c1p, s1p, c2p, s2p = tab[k, 0], tab[k, 1], tab[k, 2], tab[k, 3]
            # 1. Finger: PIP centre.
            Px, Py = 0.0 + c1p * lp, 0.0 + s1p * lp
            # 3. Crank K–B.
            wx, wy = -s1p * CI - Kx, c1p * CI - Ky
            b = wx * c1p + wy * s1p
            root1, deficit1 = _root(b * b - ((wx * wx + wy * wy) - BK * BK))
            c1 = (-b + root1 * sigma[0]) + BC
            # 2. Proximal slider body.
            Ix, Iy = 0.0 + c1p * c1, 0.0 + s1p * c1
            Cx, Cy = Ix + -s1p * CI, Iy + c1p * CI
            Bx, By = Cx - c1p * BC, Cy - s1p * BC
            Dx, Dy = Cx + c1p * CD, Cy + s1p * CD
            # 4. Middle slider body.
            wx, wy = Px - Dx, Py - Dy
            b = wx * c2p + wy * s2p
            root2, deficit2 = _root(b * b - ((wx * wx + wy * wy) - rho2))
            c2 = -b + root2 * sigma[1]
            Jx, Jy = Px + c2p * c2, Py + s2p * c2
            q_D = math.atan2(Jy - Dy, Jx - Dx) - tilt
            cD, sD = math.cos(q_D), math.sin(q_D)
            Ex, Ey = Dx + cD * DE, Dy + sD * DE
            Fx, Fy = Ex + -sD * EF, Ey + cD * EF
            # 5. Bell crank at H and coupler G–F.
            dx, dy = Fx - Hx, Fy - Hy
            dist2 = dx * dx + dy * dy
            dist, _ = _root(dist2 if dist2 > 0 else 1.0)
            inv = 1.0 / dist
            ux, uy = dx * inv, dy * inv
            a = ((dist2 + GH * GH) - FG * FG) / (dist * 2.0)
            root3, deficit3 = _root(GH * GH - a * a)
            if not dist2 > 0:                       # H = F: not closed (np.maximum, NaN kept)
                deficit3 = deficit3 if (deficit3 > GH or deficit3 != deficit3) else GH
            r3 = root3 * sigma[2]
            Gx, Gy = (Hx + ux * a) + -uy * r3, (Hy + uy * a) + ux * r3
            q_A = math.atan2(Gy - Hy, Gx - Hx) - q_shift
            Ax, Ay = Hx + math.cos(q_A) * AH, Hy + math.sin(q_A) * AH
            points = ((0.0, 0.0), (Px, Py), (Kx, Ky), (Ox, Oy), (Hx, Hy), (Ix, Iy), (Cx, Cy), (Bx, By), (Dx, Dy),
                      (Jx, Jy), (Ex, Ey), (Fx, Fy), (Gx, Gy), (Ax, Ay), (Px + c2p * lm, Py + s2p * lm))   # POINTS
            for j in range(len(points)):
                out[i, k, j, 0], out[i, k, j, 1] = points[j]
            closed[i, k] = deficit1 == 0.0 and deficit2 == 0.0 and deficit3 == 0.0
