"""The compiled enclosures: :func:`uhex.certify.enclosure.enclose` in numba.

Long because it repeats, scalar by scalar, the Taylor-dual arithmetic of :mod:`.taylor` (the
same operations, the same rounding allowances, in the same order), so that a cell costs
microseconds instead of the numpy path's ~150 µs.  Each cell's results are written to its own
rows of a preallocated output (:mod:`.numba_lanes`: ``prange`` over batches of cells), so the result does not
depend on the number of threads.  The tests hold it to the numpy path.

The construction itself runs on batches of cells in :mod:`.numba_lanes` (these operations, one
SIMD lane per cell).  Two entry points share it: :func:`enclose` writes every
quantity's forms out (as the numpy path returns them), and :func:`cell_status` decides each
constraint on the cell inside the compiled loop from only the
forms that decide it (values of the closures and windows, two partials for the ratio), as
:func:`.constraints.constraint_status` does on :func:`enclose`'s forms, bit for bit.  The
design's pose-independent duals (BK², ρ², the rotation-scaling A, …) are computed once per
design (:func:`design_constants`), not at every cell; a product with one of them
(:func:`cmul`) skips the products with its zero coefficients, which add exact zeros.
:mod:`.numba_bisection` runs the bisection itself on :func:`.numba_lanes.judge_cells_of_one_design`.

A form is a tuple (c0, c_m, c_p, c_mm, c_mp, c_pp, e); a Taylor dual a 3-tuple of forms (the
value, then the partial along each of the two seeds of :func:`.enclosure.seed_directions`).
Tuples live on the stack; the batches of :mod:`.numba_lanes` keep theirs in one scratch array.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..model.constants import ModelConstants
from .taylor import N_COEF, POWERS, TINY, W, TaylorDual
from .enclosure import row_lengths, seed_directions

#: Quantities of the output, in order (see :func:`enclose`).
QUANTITIES = ("sB", "sJ", "sG", "sA", "c1", "c2", "l_OA", "psi")
OPTS = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")
#: Functions (module, qualified name) into which numba inlines the form operations they call:
#: the lane loops of :mod:`.numba_lanes` (:func:`inlining_forms`).
_INLINING: set[tuple[str, str]] = set()


def _inline_into_lane_loops(expr, caller, callee) -> bool:
    """numba's inlining cost model for the form operations: inline them into the hot lane
    loops only.  There LLVM would leave them as calls passing 7-tuples through memory, and the
    loops would not vectorise; inlined into every one-cell function as well, they cost about
    half of the certified kernels' first compile, for no measurable speed."""
    return (caller.func_id.modname, caller.func_id.func_qualname) in _INLINING


def inlining_forms(fn):
    """``njit(**OPTS)`` with the form operations ``fn`` calls inlined by numba (a hot lane loop)."""
    _INLINING.add((fn.__module__, fn.__qualname__))
    return njit(**OPTS)(fn)


FORM_OPTS = dict(OPTS, inline=_inline_into_lane_loops)
SQRT, HALF_RSQRT, RECIP, NEG_RECIP2 = (POWERS[k] for k in ("sqrt", "half_rsqrt", "recip", "neg_recip2"))


Z = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@njit(**FORM_OPTS)
def flin(a):
    return abs(a[1]) + abs(a[2])


@njit(**FORM_OPTS)
def fquad(a):
    return abs(a[3]) + abs(a[4]) + abs(a[5])


@njit(**FORM_OPTS)
def fmag(a):
    return abs(a[0]) + flin(a) + fquad(a) + a[6]


@njit(**FORM_OPTS)
def fadd(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5],
            a[6] + b[6] + W * (fmag(a) + fmag(b)))


@njit(**FORM_OPTS)
def fneg(a):
    return (-a[0], -a[1], -a[2], -a[3], -a[4], -a[5], a[6])


@njit(**FORM_OPTS)
def fscale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s, a[3] * s, a[4] * s, a[5] * s, abs(s) * a[6] + W * abs(s) * fmag(a))


@njit(**FORM_OPTS)
def fmul(a, b):
    """As :func:`.taylor.form_mul`."""
    a0, b0 = a[0], b[0]
    la, lb, qa, qb = flin(a), flin(b), fquad(a), fquad(b)
    ma, mb = abs(a0) + la + qa, abs(b0) + lb + qb
    e = la * qb + qa * lb + qa * qb + ma * b[6] + mb * a[6] + a[6] * b[6] + W * (ma + a[6]) * (mb + b[6])
    return (a0 * b0, a0 * b[1] + a[1] * b0, a0 * b[2] + a[2] * b0, a0 * b[3] + a[3] * b0 + a[1] * b[1],
            a0 * b[4] + a[4] * b0 + a[1] * b[2] + a[2] * b[1], a0 * b[5] + a[5] * b0 + a[2] * b[2], e)


@njit(**FORM_OPTS)
def frange_lo(a):
    """The lower end of :func:`.taylor.form_range`."""
    lo = a[0] - (flin(a) + abs(a[4]) + a[6]) + min(a[3], 0.0) + min(a[5], 0.0)
    return lo - (abs(lo) * W + TINY)


@njit(**FORM_OPTS)
def frange_hi(a):
    """The upper end of :func:`.taylor.form_range`."""
    hi = a[0] + (flin(a) + abs(a[4]) + a[6]) + max(a[3], 0.0) + max(a[5], 0.0)
    return hi + (abs(hi) * W + TINY)


@njit(**FORM_OPTS)
def _power(k, p, t):
    """k·t^p for the four (k, p) of :data:`.taylor.POWERS`, by √ and ÷ (as :func:`.taylor.power`)."""
    if p == 0.5:
        return k * math.sqrt(t)
    if p == -0.5:
        return k / math.sqrt(t)
    if p == -1.0:
        return k / t
    return k / (t * t)


@njit(**OPTS)
def chebyshev(k, p, lo, hi):
    """As :func:`.taylor.chebyshev`: α, β, δ with k·t^p ∈ α·t + β ± δ on [lo, hi]."""
    width = hi - lo
    f_lo, f_hi = _power(k, p, lo), _power(k, p, hi)
    if width > 1e-9 * max(abs(hi), 1e-300):
        alpha = (f_hi - f_lo) / width
    else:
        mid = 0.5 * (lo + hi)
        alpha = p * _power(k, p, mid) / mid
    xs = min(max((alpha / (k * p)) ** (1.0 / (p - 1.0)), lo), hi)
    d1, d2, d3 = f_lo - alpha * lo, f_hi - alpha * hi, _power(k, p, xs) - alpha * xs
    d_lo, d_hi = min(d1, min(d2, d3)), max(d1, max(d2, d3))
    scale = abs(f_lo) + abs(f_hi) + abs(alpha) * (abs(lo) + abs(hi))
    return alpha, 0.5 * (d_lo + d_hi), 0.5 * (d_hi - d_lo) + W * scale + TINY


@njit(**FORM_OPTS)
def ftaylor(a, k, p):
    """The Taylor branch of :func:`fapply`: (its form, whether fapply returns it).

    fapply returns this form exactly when t > 0 on the cell and the Lagrange term is no larger
    than the quadratic one; otherwise (False) only :func:`fapply` itself decides.  Branch-free
    but for ``p`` (a constant), so a loop over cells of it vectorises."""
    lo = frange_lo(a)
    t0 = a[0]
    g0 = _power(k, p, t0)
    g1 = p * g0 / t0
    g2 = 0.5 * (p - 1.0) * g1 / t0
    g3 = abs(p * (p - 1.0) * (p - 2.0) * _power(k, p, lo)) / (6.0 * lo * lo * lo)
    d = (0.0, a[1], a[2], a[3], a[4], a[5], a[6])
    bound = flin(a) + fquad(a) + a[6]
    dd = fmul(d, d)
    b2 = bound * bound
    b3 = g3 * b2 * bound
    t_err = (abs(g1) * a[6] + abs(g2) * dd[6] + b3
             + W * (abs(g0) + abs(g1) * bound + abs(g2) * b2 + b3) + TINY)
    taylor = (g0, g1 * d[1] + g2 * dd[1], g1 * d[2] + g2 * dd[2], g1 * d[3] + g2 * dd[3],
              g1 * d[4] + g2 * dd[4], g1 * d[5] + g2 * dd[5], t_err)
    return taylor, (lo > 0.0) and (b3 <= abs(g2) * b2)


@njit(**OPTS)
def fapply(a, k, p):
    """k·t^p of a form t, as :func:`.taylor._apply` (the narrower of Taylor and linear fit); NaN unless t > 0."""
    lo = frange_lo(a)
    if not lo > 0.0:
        return (np.nan, np.nan, np.nan, np.nan, np.nan, np.nan, np.nan)
    taylor, quick = ftaylor(a, k, p)
    if quick:
        return taylor
    hi = max(frange_hi(a), lo)
    t_err = taylor[6]
    alpha, beta, delta = chebyshev(k, p, lo, hi)
    l_err = abs(alpha) * a[6] + delta + W * (abs(alpha) * fmag(a) + abs(beta))
    linear = (a[0] * alpha + beta, a[1] * alpha, a[2] * alpha, a[3] * alpha, a[4] * alpha, a[5] * alpha, l_err)
    if flin(taylor) + fquad(taylor) + t_err <= flin(linear) + fquad(linear) + l_err:
        return taylor
    return linear


# --- Taylor duals: 3-tuples of forms -------------------------------------------------------
@njit(**OPTS)
def const(x):
    return ((x, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), Z, Z)


@njit(**OPTS)
def add(a, b):
    return (fadd(a[0], b[0]), fadd(a[1], b[1]), fadd(a[2], b[2]))


@njit(**OPTS)
def neg(a):
    return (fneg(a[0]), fneg(a[1]), fneg(a[2]))


@njit(**OPTS)
def sub(a, b):
    return add(a, neg(b))


@njit(**OPTS)
def scale(a, s):
    return (fscale(a[0], s), fscale(a[1], s), fscale(a[2], s))


@njit(**OPTS)
def mul(a, b):
    """(fg)' = f'·g + f·g'."""
    v, w = a[0], b[0]
    return (fmul(v, w), fadd(fmul(a[1], w), fmul(v, b[1])), fadd(fmul(a[2], w), fmul(v, b[2])))


@njit(**FORM_OPTS)
def _fmul_by_constant(c, e, w):
    """fmul((c, 0, 0, 0, 0, 0, e), w) without its products with zero: the same bits for finite w."""
    mb = abs(w[0]) + flin(w) + fquad(w)
    ma = abs(c)
    err = ma * w[6] + mb * e + e * w[6] + W * (ma + e) * (mb + w[6])
    return (c * w[0], c * w[1], c * w[2], c * w[3], c * w[4], c * w[5], err)


@njit(**FORM_OPTS)
def _rounded(x):
    """fadd(zero form, x): x with fadd's rounding allowance."""
    return (x[0], x[1], x[2], x[3], x[4], x[5], x[6] + W * fmag(x))


@njit(**OPTS)
def cmul(a, b):
    """mul(a, b) for a constant dual a (zero partials, value (c, 0, 0, 0, 0, 0, e)), the same bits.

    The general product spends most of its work multiplying a's zero coefficients; they add
    exact zeros, so skipping them changes nothing while every operand is finite (else: mul)."""
    c, e = a[0][0], a[0][6]
    for w in b:
        if not abs(w[0]) + flin(w) + fquad(w) + w[6] < math.inf:
            return mul(a, b)
    return (_fmul_by_constant(c, e, b[0]), _rounded(_fmul_by_constant(c, e, b[1])),
            _rounded(_fmul_by_constant(c, e, b[2])))


@njit(**OPTS)
def _unary(a, value_k, value_p, factor_k, factor_p):
    g = fapply(a[0], value_k, value_p)
    f = fapply(a[0], factor_k, factor_p)
    return (g, fmul(f, a[1]), fmul(f, a[2]))


@njit(**OPTS)
def sqrt(a):
    return _unary(a, SQRT[0], SQRT[1], HALF_RSQRT[0], HALF_RSQRT[1])


@njit(**OPTS)
def recip(a):
    return _unary(a, RECIP[0], RECIP[1], NEG_RECIP2[0], NEG_RECIP2[1])


@njit(**OPTS)
def angle(centre, r_m, r_p, d):
    """θ linear in the pose with constant partials d (2 seeds × (∂ along u_MCP, ∂ along u_PIP))."""
    value = (centre, r_m, r_p, 0.0, 0.0, 0.0, 2.0 ** -40 * (abs(centre) + abs(r_m) + abs(r_p)))
    return (value, _part(d, 0), _part(d, 1))


@njit(**OPTS)
def _part(d, k):
    return (d[k, 0] + d[k, 1], 0.0, 0.0, 0.0, 0.0, 0.0, W * (abs(d[k, 0]) + abs(d[k, 1])))


@njit(**OPTS)
def cos_sin(th):
    """As :func:`.taylor.cos_sin`."""
    v = th[0]
    C, S = math.cos(v[0]), math.sin(v[0])
    d = (0.0, v[1], v[2], v[3], v[4], v[5], v[6])
    bound = flin(v) + v[6]
    dd = fmul(d, d)
    b2 = bound * bound
    rem = b2 * bound / 6.0 + W * (1.0 + bound + b2)
    hc, hs = 0.5 * C, 0.5 * S
    cv = (C, -S * d[1] - hc * dd[1], -S * d[2] - hc * dd[2], -S * d[3] - hc * dd[3], -S * d[4] - hc * dd[4],
          -S * d[5] - hc * dd[5], abs(S) * d[6] + abs(hc) * dd[6] + rem)
    sv = (S, C * d[1] - hs * dd[1], C * d[2] - hs * dd[2], C * d[3] - hs * dd[3], C * d[4] - hs * dd[4],
          C * d[5] - hs * dd[5], abs(C) * d[6] + abs(hs) * dd[6] + rem)
    ms = fneg(sv)  # (cos θ)' = −sin θ·θ', (sin θ)' = cos θ·θ'
    return ((cv, fmul(ms, th[1]), fmul(ms, th[2])), (sv, fmul(cv, th[1]), fmul(cv, th[2])))


# --- the design's constants ------------------------------------------------------------------
#: The design's pose-independent duals, computed once per design (:func:`_constants`); a
#: constant dual has zero partials and a value form (c0, 0, 0, 0, 0, 0, e), kept as (c0, e).
CONSTANTS = ("BK2", "rho2", "inv_rho2", "a11", "a12", "GH2", "FG2", "inv_BK2", "inv_GF2", "r", "AH2")
(I_BK2, I_RHO2, I_INV_RHO2, I_A11, I_A12, I_GH2, I_FG2, I_INV_BK2, I_INV_GF2, I_R,
 I_AH2) = range(len(CONSTANTS))  # their rows (compile-time constants in the kernels)


@njit(**OPTS)
def _pair(a):
    return (a[0][0], a[0][6])


@njit(**OPTS)
def _unpair(c):
    return ((c[0], 0.0, 0.0, 0.0, 0.0, 0.0, c[1]), Z, Z)


@njit(**OPTS)
def _constants(x, AH, s4):
    """The duals of :data:`CONSTANTS` for design x (the same operations as over a cell)."""
    DE, EF, FG, GH, BK, EJ = const(x[2]), const(x[3]), const(x[4]), const(x[5]), const(x[6]), const(x[8])
    BK2 = mul(BK, BK)
    rho2 = add(mul(DE, DE), mul(EJ, EJ))
    inv_rho2 = recip(rho2)
    a11 = mul(sub(mul(DE, DE), mul(EF, EJ)), inv_rho2)
    a12 = mul(mul(DE, add(EJ, EF)), inv_rho2)
    GH2, FG2 = mul(GH, GH), mul(FG, FG)
    cAH = const(AH)
    return (_pair(BK2), _pair(rho2), _pair(inv_rho2), _pair(a11), _pair(a12), _pair(GH2), _pair(FG2),
            _pair(recip(BK2)), _pair(recip(mul(GH2, FG2))), _pair(mul(const(s4 * AH), recip(GH))),
            _pair(mul(cAH, cAH)))


@njit(**OPTS)
def _constants_of(designs, mv, out):
    for i in range(designs.shape[0]):   # (a few hundred operations a design: not worth a parallel loop's compile)
        cs = _constants(designs[i], mv[6], mv[10])
        for j in range(len(CONSTANTS)):
            out[i, j, 0], out[i, j, 1] = cs[j][0], cs[j][1]


def design_constants(designs: np.ndarray, model: ModelConstants) -> np.ndarray:
    """(n, len(CONSTANTS), 2): each design's pose-independent duals, for :func:`cell_status`."""
    designs = np.ascontiguousarray(designs, dtype=float)
    out = np.empty((len(designs), len(CONSTANTS), 2))
    _constants_of(designs, model_vector(model), out)
    return out


@njit(**OPTS)
def _psi(gx, gy):
    """ψ' · GH² = g_x·g_y' − g_y·g_x' along each seed (component 0 unused)."""
    mgy = fneg(gy[0])
    return (Z, fadd(fmul(gx[0], gy[1]), fmul(mgy, gx[1])), fadd(fmul(gx[0], gy[2]), fmul(mgy, gx[2])))


def model_vector(model: ModelConstants) -> np.ndarray:
    return np.array([*model.K, *model.O, *model.H, model.AH, *(float(s) for s in model.sigma)])


def _seed_partials(model: ModelConstants) -> np.ndarray:
    """∂φ1, ∂φ2, ∂q_PIP along each seed, split as (u_MCP part, u_PIP part): the angles' partials."""
    u = seed_directions(*model.torque_ratio)
    zero = np.zeros(len(u))
    return np.stack([np.stack([-u[:, 0], zero], axis=1), -u, np.stack([zero, u[:, 1]], axis=1)])


def enclose(designs: np.ndarray, cells: np.ndarray, model: ModelConstants, Lp=None) -> dict:
    """The same enclosures as :func:`uhex.certify.enclosure.enclose` (``Lp`` per row as there), compiled."""
    from .numba_lanes import construction, enclose_cells

    n = len(cells)
    out = np.zeros((n, len(QUANTITIES), 3, N_COEF + 1))
    designs = np.ascontiguousarray(designs, dtype=float)
    tape = construction(torque=True, actuator=True, everything=True)
    enclose_cells(designs, design_constants(designs, model), np.ascontiguousarray(cells, dtype=float),
                  model_vector(model), row_lengths(Lp, model, n), _seed_partials(model), tape.rows, tape.n_slots,
                  tape.outputs, out)
    enc = {q: TaylorDual(out[:, j, :, :N_COEF], out[:, j, :, N_COEF]) for j, q in enumerate(QUANTITIES)}
    psi = enc.pop("psi")
    enc["psi"] = (psi.c[:, 1:], psi.e[:, 1:])
    return enc


# --- constraint status over one cell (what the bisection needs, nothing more) ---------------
#: Columns of :func:`cell_status`: the constraints of :func:`.constraints.constraint_status`.
STATUS = ("closure_B", "closure_J", "closure_G", "c1_min", "c1_max", "c2_min", "c2_max", "torque_ratio",
          "transmission_B", "transmission_J", "transmission_G", "transmission_A")
MAX_FLOAT = np.finfo(float).max


@njit(**OPTS)
def _down(x):
    return x - (abs(x) * W + TINY)


@njit(**OPTS)
def _up(x):
    return x + (abs(x) * W + TINY)


@njit(**OPTS)
def _finite(x):
    """As numpy's ``nan_to_num``: NaN → 0, ±∞ → ± the largest float."""
    if x != x:
        return 0.0
    return min(max(x, -MAX_FLOAT), MAX_FLOAT)


@njit(**OPTS)
def _positive_part(x):
    return x if x > 0.0 else (0.0 if x == x else np.nan)


@njit(**OPTS)
def _judge(lo, hi, strict, holds, fails, deficit, i, j):
    """As :func:`.constraints._status` for h ∈ [lo, hi] on cell i, column j."""
    if strict:
        holds[i, j], fails[i, j] = lo > 0.0, hi <= 0.0
    else:
        holds[i, j], fails[i, j] = lo >= 0.0, hi < 0.0
    deficit[i, j] = _finite(_positive_part(-lo))


@njit(**OPTS)
def _judge_ratio(a, b, holds, fails, deficit, sense, i, j):
    """As :func:`.constraints.ratio_status` for the forms a (g_lo) and b (g_hi) on cell i."""
    a_lo, a_hi, b_lo, b_hi = frange_lo(a), frange_hi(a), frange_lo(b), frange_hi(b)
    positive = (a_lo >= 0) and (b_lo >= 0) and ((a_lo > 0) or (b_lo > 0))
    negative = (a_hi <= 0) and (b_hi <= 0) and ((a_hi < 0) or (b_hi < 0))
    holds[i, j] = positive or negative
    sense[i] = (a_lo + b_lo) if positive else ((a_hi + b_hi) if negative else 0.0)
    fails[i, j] = ((a_hi < 0) and (b_lo > 0)) or ((a_lo > 0) and (b_hi < 0))
    below = _positive_part(-a_lo) + _positive_part(-b_lo)
    above = _positive_part(a_hi) + _positive_part(b_hi)
    deficit[i, j] = _finite(np.nan if (below != below or above != above) else min(below, above))


def cell_status(designs, consts, Lp, owner, cells, model: ModelConstants, torque: bool, threshold: float,
                actuator: bool):
    """(holds, fails, deficit), each (n, len(STATUS)), of every constraint on cell i for design owner[i],
    and the torque ratio's sense (n,) (:func:`.constraints.ratio_status`).

    The decisions of :func:`.constraints.constraint_status` on :func:`enclose`'s forms, bit
    for bit, without writing the forms out: only the value forms of the closures and windows
    and the two forms that decide the ratio (``torque``: the partials of l_OA; else ψ's).
    ``consts``: :func:`design_constants` of ``designs``; ``Lp`` per design; ``threshold`` the
    transmission constraint's sin²μ_min (rounded up); ``actuator``: also judge μ_A.
    """
    from .numba_lanes import construction, judge_cells

    n = len(cells)
    holds, fails = np.zeros((n, len(STATUS)), bool), np.zeros((n, len(STATUS)), bool)
    deficit, sense = np.zeros((n, len(STATUS))), np.zeros(n)
    tape = construction(bool(torque), bool(actuator))
    judge_cells(designs, consts, np.ascontiguousarray(owner, dtype=np.int64), np.ascontiguousarray(cells, dtype=float),
                model_vector(model), Lp, _seed_partials(model), window_limits(model), float(threshold), bool(torque),
                bool(actuator), tape.rows, tape.n_slots, tape.outputs, holds, fails, deficit, sense)
    return holds, fails, deficit, sense


def window_limits(model: ModelConstants) -> np.ndarray:
    """The slider windows (c1 lo, c1 hi, c2 lo, c2 hi) as :func:`.numba_lanes.judge_lane` reads them."""
    return np.array([*model.c1_limits, *model.c2_limits], dtype=float)


def judged(options):
    """What :func:`cell_status` judges under ``options``: the constraints' names, their STATUS
    columns, the transmission threshold sin²μ_min (0 if none), the ratio rule (torque?), μ_A?"""
    from .constraints import constraint_names, sin2_threshold

    names = constraint_names(options)
    threshold = sin2_threshold(options) if options.mu_min_deg > 0 else 0.0
    return (names, [STATUS.index(k) for k in names], threshold, options.ratio_on == "torque",
            "transmission_A" in names)


def constants_of_rows(designs, model: ModelConstants, rows) -> np.ndarray:
    """:func:`design_constants` of the designs ``rows`` (zeros elsewhere: never read)."""
    consts = np.zeros((len(designs), len(CONSTANTS), 2))
    consts[rows] = design_constants(designs[rows], model)
    return consts


def status_function(designs, Lp, model: ModelConstants, options, rows):
    """``status(owner, cells)`` → dict name → (holds, fails, deficit) under ``options`` (see
    :func:`uhex.certify.check.cell_judge`), from :func:`cell_status`; the constants of the
    designs ``rows`` are computed here, once."""
    names, columns, threshold, torque, actuator = judged(options)
    designs, Lp = np.ascontiguousarray(designs, dtype=float), np.ascontiguousarray(Lp, dtype=float)
    consts = constants_of_rows(designs, model, rows)

    def status(owner, cells):
        holds, fails, deficit, sense = cell_status(designs, consts, Lp, owner, cells, model, torque, threshold,
                                                   actuator)
        return {k: (holds[:, j], fails[:, j], deficit[:, j]) + ((sense,) if k == "torque_ratio" else ())
                for k, j in zip(names, columns)}
    return status
