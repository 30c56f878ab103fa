"""Clearance: no link may pass through the hand or the finger (spec, calibration stage 1).

Penetration is graded in mm and 0 when clear: how far a link dips below the back
of the hand (y < hand_back_y where x ≤ 0), and how far inside the keep-out radius
of the proximal or middle phalanx axis it comes.
"""
from __future__ import annotations

import numpy as np

from .constants import ModelConstants

#: The link segments that must stay clear (the sliders' contact stubs C–I and J–E touch by design).
SEGMENTS = (("O", "A"), ("A", "H"), ("H", "G"), ("G", "F"), ("E", "F"), ("D", "E"), ("B", "D"), ("K", "B"))


def _point_segment_distance(p, a, b):
    """Distance of points p from segments a–b (arrays (..., 2), broadcast), by components."""
    abx, aby = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    t = ((p[..., 0] - a[..., 0]) * abx + (p[..., 1] - a[..., 1]) * aby) / np.maximum(abx * abx + aby * aby, 1e-300)
    t = np.clip(t, 0.0, 1.0)
    dx, dy = p[..., 0] - (a[..., 0] + t * abx), p[..., 1] - (a[..., 1] + t * aby)
    return np.sqrt(dx * dx + dy * dy)


def _cross(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def segment_distance(a, b, c, d):
    """Distance between segments a–b and c–d (arrays (..., 2)); 0 where they cross."""
    dist = np.minimum.reduce([
        _point_segment_distance(a, c, d), _point_segment_distance(b, c, d),
        _point_segment_distance(c, a, b), _point_segment_distance(d, a, b),
    ])
    d1, d2 = _cross(b - a, c - a), _cross(b - a, d - a)
    d3, d4 = _cross(d - c, a - c), _cross(d - c, b - c)
    crossing = (d1 * d2 < 0) & (d3 * d4 < 0)
    return np.where(crossing, 0.0, dist)


def _below_hand_back(a, b, hand_back_y):
    """Greatest depth below y = hand_back_y of the part of a–b with x ≤ 0 (0 if none)."""
    ax, ay, bx, by = a[..., 0], a[..., 1], b[..., 0], b[..., 1]
    # The part of the segment with x ≤ 0 is t ∈ [t0, t1]; depth is linear in t, so its
    # maximum sits at t0 or t1.
    dx = bx - ax
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(dx != 0, -ax / dx, np.nan)
    t0 = np.where(ax <= 0, 0.0, np.where((dx < 0) & (tx <= 1), tx, np.nan))
    t1 = np.where(bx <= 0, 1.0, np.where((dx > 0) & (tx >= 0), tx, np.nan))
    depth = []
    for t in (t0, t1):
        y = ay + np.nan_to_num(t) * (by - ay)
        depth.append(np.where(np.isnan(t), 0.0, np.maximum(hand_back_y - y, 0.0)))
    return np.maximum(depth[0], depth[1])


def penetration(points: dict[str, np.ndarray], model: ModelConstants) -> np.ndarray:
    """Graded penetration per design and pose, mm (shape of the points less the last axis)."""
    c = model.clearance
    M, P, T = points["M"], points["P"], points["T"]
    total = 0.0
    for s, e in SEGMENTS:
        a, b = points[s], points[e]
        total = total + _below_hand_back(a, b, c.hand_back_y)
        total = total + np.maximum(c.proximal_radius - segment_distance(a, b, M, P), 0.0)
        total = total + np.maximum(c.middle_radius - segment_distance(a, b, P, T), 0.0)
    return total
