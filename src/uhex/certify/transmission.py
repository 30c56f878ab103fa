"""Transmission angles μ_B, μ_J, μ_G, μ_A: sampled at poses, and certified over the motion.

Each closed-form step solves a dyad; its transmission angle is the angle between the
gradients of its two constraints, folded into [0°, 90°] (90° ideal, 0° a dead point):

* μ_B: between B − K and the proximal phalanx's normal n1 (crank K–B on slider I);
* μ_J: between J − D and the middle phalanx's normal n2 (pin J in its slot);
* μ_G: between G − H and G − F (coupler F–G on the bell crank);
* μ_A: between A − O and A − H (actuator on the bell crank).

Folding: μ = atan2(|a × b|, |a · b|).  At a pose where the loop does not close μ is 0
(the dyad has no solution: beyond a dead point).  The closure arguments of the construction
are the same quantities: sin²μ_B = Δ1/BK², sin²μ_J = Δ2/ρ², sin²μ_G = |d|²·Δ3/(GH·FG)² (Δ3 of the spec), which
is how :func:`certified_min_transmission` bounds μ over pose cells.
"""
from __future__ import annotations

import numpy as np

from ..backend import linkage_points
from ..model.constants import ModelConstants, load_model
from ..model.sweep import sweep_poses
from .bounds import minimum_over_motion

ANGLES = ("B", "J", "G", "A")


def _folded(ax, ay, bx, by):
    return np.degrees(np.arctan2(np.abs(ax * by - ay * bx), np.abs(ax * bx + ay * by)))


def transmission_angles(designs, poses, model: ModelConstants, lengths=None) -> dict[str, np.ndarray]:
    """μ_B, μ_J, μ_G, μ_A in degrees, each (N, P), at ``poses`` (P, 2) in radians.

    ``lengths``: optional per-design phalanx lengths (Lp, Lm), each (N,), as for
    :func:`uhex.model.linkage.construct`.
    """
    p, closed = linkage_points(designs, poses, model, lengths)
    poses = np.atleast_2d(poses)
    phi1, phi2 = -poses[:, 0], -(poses[:, 0] + poses[:, 1])
    n1 = np.stack([-np.sin(phi1), np.cos(phi1)], axis=-1)
    n2 = np.stack([-np.sin(phi2), np.cos(phi2)], axis=-1)

    def between(a, b):
        a, b = np.broadcast_arrays(a, b)
        return _folded(a[..., 0], a[..., 1], b[..., 0], b[..., 1])

    mu = {"B": between(p["B"] - p["K"], n1), "J": between(p["J"] - p["D"], n2),
          "G": between(p["G"] - p["H"], p["G"] - p["F"]), "A": between(p["A"] - p["O"], p["A"] - p["H"])}
    return {k: np.where(closed, v, 0.0) for k, v in mu.items()}


def min_transmission(designs, model: ModelConstants | None = None, poses=None) -> dict[str, tuple]:
    """Sampled minimum of each angle over ``poses`` (default: the model's sweep).

    Returns angle → (min μ in degrees (N,), the pose attaining it (N, 2) in degrees).
    """
    model = model or load_model()
    poses = sweep_poses(model) if poses is None else np.atleast_2d(poses)
    mu = transmission_angles(designs, poses, model)
    deg = np.degrees(poses)
    return {k: (v.min(axis=1), deg[v.argmin(axis=1)]) for k, v in mu.items()}


def _mu_enclosure(name: str):
    def quantity(enc):
        s = enc[f"s{name}"]
        lo, hi = s.value
        with np.errstate(invalid="ignore"):
            mu_lo = np.degrees(np.arcsin(np.sqrt(np.clip(lo, 0.0, 1.0)))) - 1e-9
            mu_hi = np.degrees(np.arcsin(np.sqrt(np.clip(hi, 0.0, 1.0)))) + 1e-9
        return mu_lo, mu_hi, s.c[:, 0, 1], s.c[:, 0, 2]  # μ grows with sin²μ
    return quantity


def certified_min_transmission(designs, model: ModelConstants | None = None, *, tol_deg: float = 0.01,
                               min_cell_deg: float = 0.01, angles=ANGLES) -> dict[str, tuple]:
    """Per angle: (certified lower bound, attained upper bound, pose of the upper bound) of min μ.

    The lower bound holds at every pose of the continuous motion (under the assumptions of
    ``docs/certified.md``); the upper bound is attained (to rounding) at the pose returned.
    μ ∈ [0°, 90°] by definition, so a design whose loop does not close at a sampled pose has
    min μ = 0 there (no search), and a lower bound that the search could not raise (the loop
    may open inside a cell; :func:`~.bounds.minimum_over_motion` caps the cells) is 0.
    """
    model = model or load_model()
    designs = np.atleast_2d(np.asarray(designs, dtype=float))
    sampled = min_transmission(designs, model)
    opens = np.zeros(len(designs), bool)
    for lower, _ in sampled.values():
        opens |= lower <= 0.0
    search = np.flatnonzero(~opens)
    out = {}
    for x in angles:
        lower, pose = sampled[x][0].copy(), sampled[x][1].copy()
        upper = lower.copy()
        lower[search] = 0.0
        if len(search):
            lo, hi, at = minimum_over_motion(designs[search], model, _mu_enclosure(x), tol=tol_deg,
                                             min_cell_deg=min_cell_deg)
            better = hi < upper[search]
            upper[search[better]], pose[search[better]] = hi[better], at[better]
            lower[search] = np.clip(lo, 0.0, upper[search])
        out[x] = (lower, upper, pose)
    return out
