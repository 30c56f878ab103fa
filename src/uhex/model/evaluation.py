"""Evaluation of designs over the sweep: feasibility, graded violation and objective.

Feasible (spec, "Sweep, constraints, objective") means at every pose: the loop
closes, c1 and c2 stay in their slider windows, and 0.05 ≤ τ_MCP/τ_PIP ≤ 20.
The objective is |τ| = √(τ_MCP² + τ_PIP²) at the fully closed pose, for a unit
actuator force (N·mm per N).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .clearance import penetration
from .constants import ModelConstants
from .design import as_designs
from .linkage import Linkage, construct
from .sweep import sweep_poses


@dataclass
class Evaluation:
    """Per-design results, each an array over the designs (first axis)."""

    feasible: np.ndarray
    violation: np.ndarray      # 0 exactly when feasible, grows with the distance from it
    magnitude: np.ndarray      # |τ| at the closed pose (N·mm); NaN if that pose does not close
    tau_mcp: np.ndarray
    tau_pip: np.ndarray
    closed_ok: np.ndarray      # the loop closes at every pose
    sliders_ok: np.ndarray
    ratio_ok: np.ndarray
    first_failure: np.ndarray  # index of the first pose that fails any check, −1 if none
    c1_range: np.ndarray       # (N, 2) min/max over the sweep
    c2_range: np.ndarray
    stroke: np.ndarray         # actuator stroke max(l_OA) − min(l_OA), mm
    violation_parts: dict      # closure (mm + penalty per open pose), sliders (mm), ratio (log units), clearance (mm)
    penetration: np.ndarray | None = None  # clearance penetration (mm), when computed

    def __len__(self) -> int:
        return len(self.feasible)

    def _map(self, fn) -> "Evaluation":
        """This evaluation with ``fn`` applied to every per-design array."""
        out = {k: fn(v) for k, v in vars(self).items() if k not in ("violation_parts", "penetration")}
        return Evaluation(**out, violation_parts={k: fn(v) for k, v in self.violation_parts.items()},
                          penetration=None if self.penetration is None else fn(self.penetration))

    def take(self, rows) -> "Evaluation":
        """The designs ``rows`` (indices or a mask) of this evaluation, in that order."""
        return self._map(lambda a: a[rows])

    def per_finger(self, n_fingers: int) -> "Evaluation":
        """Rows design-major over (design, finger) pairs → arrays (N, F, …)."""
        return self._map(lambda a: a.reshape((-1, n_fingers) + a.shape[1:]))

    def pairs(self) -> "Evaluation":
        """The inverse of :meth:`per_finger`: arrays (N, F, …) → rows design-major over the pairs."""
        return self._map(lambda a: a.reshape((-1,) + a.shape[2:]))

    def fingers(self, idx) -> "Evaluation":
        """The fingers ``idx`` (a list) of a :meth:`per_finger` evaluation, in that order (arrays (N, len(idx), …))."""
        return self._map(lambda a: a[:, list(idx)])

    def finger(self, f: int) -> "Evaluation":
        """Finger ``f``'s results from a :meth:`per_finger` evaluation (arrays over the designs)."""
        return self._map(lambda a: a[:, f])

    def failing(self) -> np.ndarray:
        """Per design the first failing check (closure, sliders, torque_ratio, else clearance), "" if feasible."""
        out = np.where(self.feasible, "", "clearance").astype(object)
        for name, ok in (("torque_ratio", self.ratio_ok), ("sliders", self.sliders_ok), ("closure", self.closed_ok)):
            out = np.where(~self.feasible & ~ok, name, out)
        return out

    def row(self, i: int) -> dict:
        """One design's results as plain numbers."""
        out = {
            "feasible": bool(self.feasible[i]),
            "magnitude": _num(self.magnitude[i]),
            "tau_mcp": _num(self.tau_mcp[i]),
            "tau_pip": _num(self.tau_pip[i]),
            "violation": float(self.violation[i]),
            "checks": {"closed": bool(self.closed_ok[i]), "sliders": bool(self.sliders_ok[i]),
                       "torque_ratio": bool(self.ratio_ok[i])},
            "first_failure_pose": int(self.first_failure[i]),
            "c1_range": [_num(v) for v in self.c1_range[i]],
            "c2_range": [_num(v) for v in self.c2_range[i]],
            "stroke": _num(self.stroke[i]),
            "violation_parts": {k: float(v[i]) for k, v in self.violation_parts.items()},
        }
        if self.penetration is not None:
            out["clearance_penetration"] = float(self.penetration[i])
        return out


def _num(x):
    x = float(x)
    return x if np.isfinite(x) else None


#: Cap of the ratio's log-distance (a fixed number, so narrowing [lo, hi] never lowers it).
RATIO_CAP = 6.0
#: What a pose that does not close adds to the violation besides its deficit: the largest
#: ratio term a closing pose can have, so losing closure never lowers the violation.
OPEN_POSE_PENALTY = RATIO_CAP + np.pi / 4


def ratio_distance(tau_mcp, tau_pip, lo: float, hi: float) -> np.ndarray:
    """Graded distance of τ_MCP/τ_PIP outside [lo, hi]; 0 inside.

    Same-sign torques: the log-distance max(0, ln lo − ln r, ln r − ln hi), capped at
    RATIO_CAP.  Opposite signs (or a zero torque): the cap plus the angle by which the
    torque vector lies outside the same-sign quadrants (at most π/4), so the measure
    stays finite and continuous through a sign change.
    """
    cap = RATIO_CAP
    a, b = np.abs(tau_mcp), np.abs(tau_pip)
    same_sign = tau_mcp * tau_pip > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        log_r = np.log(a) - np.log(b)
    log_dist = np.minimum(np.maximum.reduce([np.zeros_like(a), np.log(lo) - log_r, log_r - np.log(hi)]), cap)
    angle_out = np.arctan2(np.minimum(a, b), np.maximum(a, b))  # 0 on an axis, π/4 on the diagonal
    return np.where(same_sign, np.nan_to_num(log_dist, nan=cap), cap + angle_out)


def assess(link: Linkage, model: ModelConstants, *, with_clearance: bool | None = None) -> Evaluation:
    """Checks, violation and objective of a constructed sweep (last pose = closed pose)."""
    closed_pose = link.closed  # (N, P)
    c1, c2 = link.c1.v, link.c2.v
    tau_mcp, tau_pip = link.l_OA.d[..., 0], link.l_OA.d[..., 1]
    (c1_lo, c1_hi), (c2_lo, c2_hi) = model.c1_limits, model.c2_limits
    lo, hi = model.torque_ratio

    slider_overrun = (np.maximum(c1_lo - c1, 0) + np.maximum(c1 - c1_hi, 0)
                      + np.maximum(c2_lo - c2, 0) + np.maximum(c2 - c2_hi, 0))
    # The ratio is judged only where the loop closes.  A pose that does not close counts
    # its deficit (mm) plus the worst ratio term, so the violation never drops as closure
    # is lost.
    ratio_dist = np.where(closed_pose, ratio_distance(tau_mcp, tau_pip, lo, hi), 0.0)
    deficit = link.deficit.sum(axis=-1)
    closure = np.where(closed_pose, 0.0, deficit + OPEN_POSE_PENALTY)

    parts = {"closure": closure.sum(axis=1), "sliders": slider_overrun.sum(axis=1),
             "ratio": ratio_dist.sum(axis=1)}
    pose_fails = (closure > 0) | (slider_overrun > 0) | (ratio_dist > 0)
    pen = None
    if with_clearance is None:
        with_clearance = model.clearance.as_constraint
    if with_clearance:
        pen_pose = penetration({k: v.value() for k, v in link.points.items()}, model)
        pen = pen_pose.sum(axis=1)
        if model.clearance.as_constraint:
            parts["clearance"] = pen
            pose_fails |= pen_pose > 0
    violation = sum(parts.values())
    feasible = violation == 0.0

    tm = np.where(closed_pose[:, -1], tau_mcp[:, -1], np.nan)
    tp = np.where(closed_pose[:, -1], tau_pip[:, -1], np.nan)
    magnitude = np.hypot(tm, tp)
    first_failure = np.where(pose_fails.any(axis=1), pose_fails.argmax(axis=1), -1)
    l_OA = np.where(closed_pose, link.l_OA.v, np.nan)
    with np.errstate(invalid="ignore"):
        stroke = np.nanmax(l_OA, axis=1, initial=-np.inf) - np.nanmin(l_OA, axis=1, initial=np.inf)
    return Evaluation(
        feasible=feasible, violation=violation, magnitude=magnitude, tau_mcp=tm, tau_pip=tp,
        closed_ok=~(closure > 0).any(axis=1), sliders_ok=~(slider_overrun > 0).any(axis=1),
        ratio_ok=~(ratio_dist > 0).any(axis=1), first_failure=first_failure,
        c1_range=np.stack([c1.min(axis=1), c1.max(axis=1)], axis=1),
        c2_range=np.stack([c2.min(axis=1), c2.max(axis=1)], axis=1),
        stroke=np.where(np.isfinite(stroke), stroke, np.nan), violation_parts=parts, penetration=pen)


def evaluate_numpy(designs, model: ModelConstants, *, with_clearance: bool | None = None) -> Evaluation:
    """The numpy reference path: construct the whole sweep at once, then assess it.

    ``designs``: one 9-vector or an (N, 9) array of link lengths, each real, finite and
    within LENGTH_RANGE_MM (1e-3 … 1e4 mm), else DesignError (see :func:`as_designs`).
    """
    designs = as_designs(designs)
    return assess(construct(designs, sweep_poses(model), model), model, with_clearance=with_clearance)


def evaluate_numpy_fingers(designs, Lp, Lm, model: ModelConstants, *, with_clearance: bool | None = None) -> Evaluation:
    """The numpy reference over designs × fingers of phalanx lengths ``Lp``, ``Lm`` (F,): the
    (design, finger) pairs in one broadcast construction, returned as arrays (N, F, …)."""
    designs = as_designs(designs)
    Lp, Lm = np.atleast_1d(np.asarray(Lp, dtype=float)), np.atleast_1d(np.asarray(Lm, dtype=float))
    n = len(designs)
    link = construct(np.repeat(designs, len(Lp), axis=0), sweep_poses(model), model,
                     lengths=(np.tile(Lp, n), np.tile(Lm, n)))
    return assess(link, model, with_clearance=with_clearance).per_finger(len(Lp))
