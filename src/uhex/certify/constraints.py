"""The certified formulation's constraints, decided on a pose cell from their enclosures.

Every constraint is a function h of the pose that must satisfy h ≥ 0 (or h > 0) at every pose.
On a cell with enclosure [lo, hi] of h the constraint *holds* if lo ≥ 0 (lo > 0 for a strict
one), *fails* (at every pose of the cell) if hi < 0 (hi ≤ 0 for a strict one), and is
*undecided* otherwise; a NaN bound (nothing known) is undecided.  Its *deficit* on the cell,
max(0, −lo), grades how far the enclosure reaches below zero.

==================  =====================================  ==========================
name                h                                      unit of the deficit
==================  =====================================  ==========================
closure_B/J/G       sin²μ = Δ/L² (each square-root          1 (sin²μ)
                    argument, normalised), > 0
c1_min, c1_max      c1 − c1_min, c1_max − c1                mm
c2_min, c2_max      c2 − c2_min, c2_max − c2                mm
torque_ratio        see :func:`ratio_status`                N·mm per N
transmission_X      sin²μ_X − sin²μ_min (X in B, J, G, A)   1 (sin²μ)
==================  =====================================  ==========================

The closure constraints are strict because the torques need the square roots' derivatives
(Δ = 0 is a dead point, where |τ| is unbounded); Δ3 > 0 also implies H ≠ F.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.constants import ModelConstants
from .taylor import TaylorDual, down, form_range, up

CLOSURES = ("closure_B", "closure_J", "closure_G")
WINDOWS = ("c1_min", "c1_max", "c2_min", "c2_max")
#: Order in which a failing constraint is named (the first that fails).
ORDER = CLOSURES + WINDOWS + ("torque_ratio",)
#: The transmission angles the certified formulation constrains by default (μ_A is reported).
DEFAULT_MU_ANGLES = ("B", "J", "G")
RATIO_ON = ("torque", "direction")


@dataclass(frozen=True)
class Options:
    """What the certified check requires besides closure and the slider windows.

    ``mu_min_deg`` > 0: μ_X ≥ μ_min for X in ``mu_angles`` at every pose.
    ``ratio_on``: "torque" judges lo ≤ τ_MCP/τ_PIP ≤ hi on the torques themselves (a pose
    where the actuator is at a dead point, τ = 0, fails); "direction" judges it on the
    torque vector's direction, the gradient of the bell crank's angle ψ (τ = (dl_OA/dψ)·∇ψ,
    so the two agree wherever τ ≠ 0, and the actuator's own dead point μ_A = 0 is left to
    the transmission constraint on μ_A).
    """

    mu_min_deg: float = 0.0
    mu_angles: tuple = DEFAULT_MU_ANGLES
    ratio_on: str = "torque"

    def __post_init__(self):
        if self.ratio_on not in RATIO_ON:
            raise ValueError(f"ratio_on must be one of {RATIO_ON}, got {self.ratio_on!r}")
        if not (math.isfinite(self.mu_min_deg) and 0.0 <= self.mu_min_deg < 90.0):
            raise ValueError(f"mu_min_deg must lie in [0, 90), got {self.mu_min_deg!r}")


def constraint_names(options: Options) -> list[str]:
    """The constraints judged under ``options``, in the order :func:`constraint_status` returns them."""
    names = list(ORDER)
    if options.mu_min_deg > 0:
        names += [f"transmission_{x}" for x in options.mu_angles]
    return names


def sin2_threshold(options: Options) -> float:
    """sin²μ_min, rounded up: the transmission constraint's bound on the closure arguments."""
    return float(up(math.sin(math.radians(options.mu_min_deg)) ** 2))


def _status(lo, hi, strict: bool):
    with np.errstate(invalid="ignore"):
        holds = lo > 0 if strict else lo >= 0
        fails = hi <= 0 if strict else hi < 0
    return holds, fails, np.nan_to_num(np.maximum(-lo, 0.0), nan=0.0)


def ratio_status(g_lo, g_hi):
    """lo ≤ τ_MCP/τ_PIP ≤ hi with τ_PIP ≠ 0, without a division and without τ_PIP itself.

    With g_lo = τ_MCP − lo·τ_PIP and g_hi = hi·τ_PIP − τ_MCP, g_lo + g_hi = (hi − lo)·τ_PIP
    (hi > lo > 0), so the ratio lies in [lo, hi] with τ_PIP ≠ 0 exactly when g_lo ≥ 0,
    g_hi ≥ 0 and not both are 0 (then τ_PIP > 0), or g_lo ≤ 0, g_hi ≤ 0 and not both are 0
    (τ_PIP < 0; then τ_MCP has τ_PIP's sign, since lo > 0).  On a cell it *holds* when the
    enclosures show one of these everywhere: both lower ends ≥ 0 and one > 0 (τ_PIP ≥
    (lo_a + lo_b)/(hi − lo) > 0 on the whole cell), or the mirror image; it *fails* when
    g_lo and g_hi have strictly opposite signs.  Each argument is an enclosure (lo, hi).

    Returns (holds, fails, deficit, sense): ``sense`` is lo_a + lo_b (> 0) where it holds
    with τ_PIP > 0, hi_a + hi_b (< 0) where it holds with τ_PIP < 0, else 0.  Two cells that
    hold with opposite senses prove a failure between them (docs/certified.md, "Sign reversal").
    """
    (a_lo, a_hi), (b_lo, b_hi) = g_lo, g_hi
    with np.errstate(invalid="ignore"):
        positive = (a_lo >= 0) & (b_lo >= 0) & ((a_lo > 0) | (b_lo > 0))
        negative = (a_hi <= 0) & (b_hi <= 0) & ((a_hi < 0) | (b_hi < 0))
        fails = ((a_hi < 0) & (b_lo > 0)) | ((a_lo > 0) & (b_hi < 0))
        deficit = np.minimum(np.maximum(-a_lo, 0) + np.maximum(-b_lo, 0), np.maximum(a_hi, 0) + np.maximum(b_hi, 0))
        sense = np.where(positive, a_lo + b_lo, np.where(negative, a_hi + b_hi, 0.0))
    return positive | negative, fails, np.nan_to_num(deficit, nan=0.0), sense


def constraint_status(enc: dict[str, TaylorDual], model: ModelConstants, options: Options = Options()) -> dict[str, tuple]:
    """(holds, fails, deficit) of every constraint on every cell of the enclosures ``enc``."""
    out = {f"closure_{x}": _status(*enc[f"s{x}"].value, strict=True) for x in "BJG"}
    for name, q, limit, side in (("c1_min", "c1", model.c1_limits[0], -1), ("c1_max", "c1", model.c1_limits[1], 1),
                                 ("c2_min", "c2", model.c2_limits[0], -1), ("c2_max", "c2", model.c2_limits[1], 1)):
        lo, hi = enc[q].value
        h = (down(lo - limit), up(hi - limit)) if side < 0 else (down(limit - hi), up(limit - lo))
        out[name] = _status(*h, strict=False)
    if options.ratio_on == "torque":
        tau = enc["l_OA"]
        out["torque_ratio"] = ratio_status(tau.partial(0), tau.partial(1))
    else:
        c, e = enc["psi"]
        out["torque_ratio"] = ratio_status(*(form_range(c[:, j], e[:, j]) for j in (0, 1)))
    if options.mu_min_deg > 0:
        threshold = sin2_threshold(options)
        for x in options.mu_angles:
            lo, hi = enc[f"s{x}"].value
            out[f"transmission_{x}"] = _status(down(lo - threshold), up(hi - threshold), strict=False)
    return out
