"""The compiled construction over a batch of cells: :data:`LANES` cells at once, in SIMD lanes.

Long because it spells out, step by step, each operation's lane loop, the construction as a
tape, the filling of its inputs and the judging of its outputs.

:mod:`.numba_enclosure` defines the Taylor-dual arithmetic on one cell (forms as stack tuples).
Here the same operations run on :data:`LANES` cells side by side, so that the CPU's vector
units do them together: each dual of the construction is a *slot* of a flat scratch array,
its 3 forms × 7 coefficients each stored for the :data:`LANES` cells contiguously, and each
operation is a loop over the lanes that applies the one-cell operation of
:mod:`.numba_enclosure` (``fmul``, ``fadd``, …) to each lane.  Every lane therefore gets the
one-cell result bit for bit (the same operations in the same order; branches such as
``fapply``'s run lane by lane); the tests hold each lane operation to the one-cell one, a
cell's verdict to its neighbours in a batch, and the whole to the numpy path.

The construction (steps 3–6 of :func:`.enclosure.enclose`) is a *tape*: a list of rows
(operation, result slot, operand slots) written once below by :func:`construction`, in the
order of the one-cell construction, and run by :func:`run`.  Two details make LLVM vectorise
the lane loops: each operation works on the fixed work slots 0 and 1 (into 2), to which
:func:`run` copies its operands (fixed slots let it prove that they do not overlap), and the
scratch is indexed with unsigned integers (no negative-index wrap-around in the loop).  One
loop per operation, not one per row of the tape, keeps the compile time in bounds.
"""
from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit, prange, uint64

from .numba_enclosure import (FORM_OPTS, I_A11, I_A12, I_AH2, I_BK2, I_FG2, I_GH2, I_INV_BK2, I_INV_GF2,
                              I_INV_RHO2, I_R, I_RHO2, HALF_RSQRT, NEG_RECIP2, OPTS, RECIP, SQRT, _down,
                              _fmul_by_constant, _judge, _judge_ratio, _psi, _rounded, _unpair, _up, angle, const,
                              cos_sin, fadd,
                              fapply, ftaylor, flin, fmul, fneg, fquad, frange_hi, frange_lo, fscale, inlining_forms, mul)

#: Cells per batch (8 doubles: one AVX-512 register, two AVX2 ones).
LANES = 8
FORM = 7 * LANES       # one form (7 coefficients) of LANES cells
DUAL = 3 * FORM        # one Taylor dual (value and two partials) of LANES cells


# --- the scratch: slot s, form k, lane l ---------------------------------------------------------
@njit(**FORM_OPTS)
def _at(slot):
    """The offset of a slot in the scratch (unsigned)."""
    return uint64(slot * DUAL)


@njit(**FORM_OPTS)
def _get(S, base, k, l):
    """Form k of the dual at offset ``base``, lane l (unsigned), as a 7-tuple."""
    i = base + uint64(k * FORM) + l
    return (S[i], S[i + uint64(LANES)], S[i + uint64(2 * LANES)], S[i + uint64(3 * LANES)], S[i + uint64(4 * LANES)],
            S[i + uint64(5 * LANES)], S[i + uint64(6 * LANES)])


@njit(**FORM_OPTS)
def _set(S, base, k, l, f):
    i = base + uint64(k * FORM) + l
    S[i] = f[0]
    S[i + uint64(LANES)] = f[1]
    S[i + uint64(2 * LANES)] = f[2]
    S[i + uint64(3 * LANES)] = f[3]
    S[i + uint64(4 * LANES)] = f[4]
    S[i + uint64(5 * LANES)] = f[5]
    S[i + uint64(6 * LANES)] = f[6]


@njit(**FORM_OPTS)
def _dual(S, slot, l):
    """Lane l of a slot as a one-cell dual (3-tuple of forms)."""
    base, u = _at(slot), uint64(l)
    return (_get(S, base, 0, u), _get(S, base, 1, u), _get(S, base, 2, u))


@njit(**FORM_OPTS)
def _put(S, slot, l, d):
    base, u = _at(slot), uint64(l)
    _set(S, base, 0, u, d[0])
    _set(S, base, 1, u, d[1])
    _set(S, base, 2, u, d[2])


# --- the operations: work slots 0 and 1 into 2, as the one-cell add, sub, … ---------------------
A_, B_, O_ = 0, 1, 2


@inlining_forms
def _add(S):
    O, A, B = _at(O_), _at(A_), _at(B_)
    for k in range(3):
        for j in range(LANES):
            l = uint64(j)
            _set(S, O, k, l, fadd(_get(S, A, k, l), _get(S, B, k, l)))


@inlining_forms
def _sub(S):
    """add(a, neg(b))."""
    O, A, B = _at(O_), _at(A_), _at(B_)
    for k in range(3):
        for j in range(LANES):
            l = uint64(j)
            _set(S, O, k, l, fadd(_get(S, A, k, l), fneg(_get(S, B, k, l))))


@inlining_forms
def _neg(S):
    O, A = _at(O_), _at(A_)
    for k in range(3):
        for j in range(LANES):
            l = uint64(j)
            _set(S, O, k, l, fneg(_get(S, A, k, l)))


@inlining_forms
def _scale(S):
    """scale(a, s) with each lane's s in the first LANES entries of work slot 1."""
    O, A, B = _at(O_), _at(A_), _at(B_)
    for k in range(3):
        for j in range(LANES):
            l = uint64(j)
            _set(S, O, k, l, fscale(_get(S, A, k, l), S[B + l]))


@inlining_forms
def _mul(S):
    """(fg)' = f'·g + f·g', as the one-cell mul."""
    O, A, B = _at(O_), _at(A_), _at(B_)
    for j in range(LANES):
        l = uint64(j)
        v, w = _get(S, A, 0, l), _get(S, B, 0, l)
        _set(S, O, 0, l, fmul(v, w))
        _set(S, O, 1, l, fadd(fmul(_get(S, A, 1, l), w), fmul(v, _get(S, B, 1, l))))
        _set(S, O, 2, l, fadd(fmul(_get(S, A, 2, l), w), fmul(v, _get(S, B, 2, l))))


@njit(**FORM_OPTS)
def _finite(w):
    return abs(w[0]) + flin(w) + fquad(w) + w[6] < math.inf


@inlining_forms
def _cmul(S):
    """The one-cell cmul (a a constant dual): the general product in a lane whose b is not finite."""
    O, A, B = _at(O_), _at(A_), _at(B_)
    finite = 0
    for j in range(LANES):
        l = uint64(j)
        c, e = S[A + l], S[A + uint64(6 * LANES) + l]
        w0, w1, w2 = _get(S, B, 0, l), _get(S, B, 1, l), _get(S, B, 2, l)
        _set(S, O, 0, l, _fmul_by_constant(c, e, w0))
        _set(S, O, 1, l, _rounded(_fmul_by_constant(c, e, w1)))
        _set(S, O, 2, l, _rounded(_fmul_by_constant(c, e, w2)))
        finite += 1 if (_finite(w0) and _finite(w1) and _finite(w2)) else 0
    if finite < LANES:
        for j in range(LANES):
            b = _dual(S, B_, j)
            if not (_finite(b[0]) and _finite(b[1]) and _finite(b[2])):
                _put(S, O_, j, mul(_dual(S, A_, j), b))


@inlining_forms
def _unary(S, value_k, value_p, factor_k, factor_p):
    """The one-cell sqrt or recip: g(a) and (its factor)·a'.  fapply's Taylor branch for every
    lane at once; fapply itself in a lane where that branch is not the one it takes."""
    O, A, F = _at(O_), _at(A_), _at(B_)
    quick = 0
    for j in range(LANES):
        l = uint64(j)
        v = _get(S, A, 0, l)
        g, g_quick = ftaylor(v, value_k, value_p)
        f, f_quick = ftaylor(v, factor_k, factor_p)
        _set(S, O, 0, l, g)
        _set(S, F, 0, l, f)
        quick += 1 if (g_quick and f_quick) else 0
    if quick < LANES:
        for j in range(LANES):
            l = uint64(j)
            v = _get(S, A, 0, l)
            if not (ftaylor(v, value_k, value_p)[1] and ftaylor(v, factor_k, factor_p)[1]):
                _set(S, O, 0, l, fapply(v, value_k, value_p))
                _set(S, F, 0, l, fapply(v, factor_k, factor_p))
    for j in range(LANES):
        l = uint64(j)
        f = _get(S, F, 0, l)
        _set(S, O, 1, l, fmul(f, _get(S, A, 1, l)))
        _set(S, O, 2, l, fmul(f, _get(S, A, 2, l)))


@njit(**OPTS)
def _sqrt(S):
    _unary(S, SQRT[0], SQRT[1], HALF_RSQRT[0], HALF_RSQRT[1])


@njit(**OPTS)
def _recip(S):
    _unary(S, RECIP[0], RECIP[1], NEG_RECIP2[0], NEG_RECIP2[1])


@njit(**OPTS)
def _copy(S, to, frm):
    T, F = _at(to), _at(frm)
    for i in range(DUAL):
        S[T + uint64(i)] = S[F + uint64(i)]


ADD, SUB, NEG, SCALE, MUL, CMUL, SQRT_, RECIP_ = range(8)


@njit(**OPTS)
def run(S, tape):
    """Every row (operation, result, a, b) of ``tape`` on the scratch S (for SCALE, b is the row
    of the scale factors in slot :data:`SCALES`)."""
    for t in range(tape.shape[0]):
        op, out, a, b = tape[t, 0], tape[t, 1], tape[t, 2], tape[t, 3]
        _copy(S, A_, a)
        if op == SCALE:
            F, R = _at(B_), _at(SCALES) + uint64(b * LANES)
            for j in range(LANES):
                S[F + uint64(j)] = S[R + uint64(j)]
            _scale(S)
        elif op == NEG:
            _neg(S)
        elif op == SQRT_:
            _sqrt(S)
        elif op == RECIP_:
            _recip(S)
        else:
            _copy(S, B_, b)
            if op == ADD:
                _add(S)
            elif op == SUB:
                _sub(S)
            elif op == MUL:
                _mul(S)
            else:
                _cmul(S)
        _copy(S, out, O_)


# --- the tape of the construction -----------------------------------------------------------------
#: The slots filled before the tape runs: the work slots, the scale factors, the angles' cos
#: and sin over each lane's cell (:func:`fill_pose`), the design's lengths and pose-independent
#: duals as constant duals (:func:`fill_design`).
INPUTS = ("work a", "work b", "work out", "scales", "cos1", "sin1", "cos2", "sin2", "cosP", "sinP",
          "BC", "CD", "CI", "Lp", "Hx", "Hy", "OHx", "OHy",
          "BK2", "rho2", "a11", "a12", "GH2", "FG2", "r", "inv_BK2", "inv_rho2", "inv_GF2", "AH2")
SLOT = {k: i for i, k in enumerate(INPUTS)}
(_, _, _, SCALES, COS1, _, COS2, _, COSP, _, BC, CD, CI, LP, HX, HY, OHX, OHY) = range(18)
#: Rows of the scale factors (model constants; Lp per lane).
FACTORS = ("-Kx", "Ky", "Kx", "s1", "s2", "s3", "half", "Lp")
#: The design constants of :data:`.numba_enclosure.CONSTANTS` read into slots, by slot name.
DESIGN_ROWS = np.array([(SLOT[name], row) for name, row in (
    ("BK2", I_BK2), ("rho2", I_RHO2), ("a11", I_A11), ("a12", I_A12), ("GH2", I_GH2), ("FG2", I_FG2), ("r", I_R),
    ("inv_BK2", I_INV_BK2), ("inv_rho2", I_INV_RHO2), ("inv_GF2", I_INV_GF2), ("AH2", I_AH2))], dtype=np.int64)


class _Writer:
    """Writes the rows of a tape; each operation returns its result's slot."""

    def __init__(self):
        self.rows, self.next = [], len(INPUTS)

    def __getitem__(self, name):
        return SLOT[name]

    def _row(self, op, a, b=0):
        self.rows.append((op, self.next, a, b))
        self.next += 1
        return self.next - 1

    def scale(self, a, factor):
        return self._row(SCALE, a, FACTORS.index(factor))

    # add(a, b), sub(a, b), mul(a, b), cmul(a, b), neg(a), sqrt(a), recip(a): each one row
    add, sub, mul, cmul = (lambda self, a, b, op=op: self._row(op, a, b) for op in (ADD, SUB, MUL, CMUL))
    neg, sqrt, recip = (lambda self, a, op=op: self._row(op, a) for op in (NEG, SQRT_, RECIP_))


#: The results a tape makes (their slots in :class:`Tape`'s ``outputs``, 0 where not made).
OUTPUTS = ("d1", "d2", "d3", "c1", "c2", "gx", "gy", "ahx", "ahy", "oax", "oay", "l2", "l_OA",
           "sB", "sJ", "sG", "sA")


@functools.lru_cache(maxsize=None)
def construction(torque: bool, actuator: bool, everything: bool = False) -> "Tape":
    """Steps 3–6 of :func:`.enclosure.enclose` as a tape, in the order of the one-cell construction.

    ``torque``: also l_OA (the ratio judged on its partials); ``actuator``: also the vectors O→A
    and H→A (μ_A); ``everything``: also the closures' and μ_A's sin² forms (:func:`enclose`).
    Written once per combination (cached; the tape is read, never changed).
    """
    return _reuse_slots(*written(torque, actuator, everything))


def written(torque: bool, actuator: bool, everything: bool = False) -> tuple[list, dict]:
    """The rows of :func:`construction`, each result in a new slot, and the outputs' slots by name."""
    t = _Writer()
    cos1, sin1, cos2, sin2, cosP, sinP = (t[k] for k in ("cos1", "sin1", "cos2", "sin2", "cosP", "sinP"))
    cBC, cCD, cCI = t["BC"], t["CD"], t["CI"]
    kn = t.add(t.scale(sin1, "-Kx"), t.scale(cos1, "Ky"))
    ke = t.add(t.scale(cos1, "Kx"), t.scale(sin1, "Ky"))
    x = t.sub(cCI, kn)
    d1 = t.sub(t["BK2"], t.mul(x, x))
    c1 = t.add(t.add(ke, t.scale(t.sqrt(d1), "s1")), cBC)
    m = t.sub(t.sub(t["Lp"], c1), cCD)
    x = t.sub(t.mul(m, sinP), t.cmul(cCI, cosP))
    d2 = t.sub(t["rho2"], t.mul(x, x))
    c2 = t.add(t.neg(t.add(t.mul(m, cosP), t.cmul(cCI, sinP))), t.scale(t.sqrt(d2), "s2"))
    x = t.add(c1, cCD)
    Dx = t.sub(t.mul(x, cos1), t.cmul(cCI, sin1))
    Dy = t.add(t.mul(x, sin1), t.cmul(cCI, cos1))
    vx = t.sub(t.add(t.scale(cos1, "Lp"), t.mul(c2, cos2)), Dx)
    vy = t.sub(t.add(t.scale(sin1, "Lp"), t.mul(c2, sin2)), Dy)
    dx = t.sub(t.sub(t.add(Dx, t.cmul(t["a11"], vx)), t.cmul(t["a12"], vy)), t["Hx"])
    dy = t.sub(t.add(t.add(Dy, t.cmul(t["a12"], vx)), t.cmul(t["a11"], vy)), t["Hy"])
    dist2 = t.add(t.mul(dx, dx), t.mul(dy, dy))
    kk = t.scale(t.sub(t.add(dist2, t["GH2"]), t["FG2"]), "half")
    d3 = t.sub(t.cmul(t["GH2"], dist2), t.mul(kk, kk))
    root3 = t.scale(t.sqrt(d3), "s3")
    inv_dist2 = t.recip(dist2)
    gx = t.mul(t.sub(t.mul(kk, dx), t.mul(root3, dy)), inv_dist2)
    gy = t.mul(t.add(t.mul(kk, dy), t.mul(root3, dx)), inv_dist2)
    out = dict(d1=d1, d2=d2, d3=d3, c1=c1, c2=c2, gx=gx, gy=gy)
    if torque or actuator or everything:
        # step 6: the bell-crank arm H→A = r·(g rotated by −90°) and the actuator's vector O→A
        ahx, ahy = t.cmul(t["r"], gy), t.neg(t.cmul(t["r"], gx))
        oax, oay = t.add(ahx, t["OHx"]), t.add(ahy, t["OHy"])
        l2 = t.add(t.mul(oax, oax), t.mul(oay, oay))
        out.update(ahx=ahx, ahy=ahy, oax=oax, oay=oay, l2=l2)
        if torque or everything:
            out["l_OA"] = t.sqrt(l2)
    if everything:
        out.update(sB=t.mul(d1, t["inv_BK2"]), sJ=t.mul(d2, t["inv_rho2"]), sG=t.mul(d3, t["inv_GF2"]))
        cross = t.sub(t.mul(out["oax"], out["ahy"]), t.mul(out["oay"], out["ahx"]))
        out["sA"] = t.mul(t.mul(cross, cross), t.recip(t.mul(out["l2"], t["AH2"])))
    return t.rows, out


#: The operations whose fourth entry is a slot (for SCALE it is a factor's row; NEG, SQRT, RECIP: unused).
_TWO_OPERANDS = (ADD, SUB, MUL, CMUL)


def _reuse_slots(rows, out) -> "Tape":
    """The tape of ``rows`` with each result in the slot of one no longer needed (linear scan).

    Every row writes a new slot; here a result takes, once its operands are read, the most
    recently freed slot (the outputs stay to the end, the inputs are never written).  The same
    operations on the same values, in fewer slots (the bisection's tape: 42 instead of 110), whose
    recently written slots are still in the core's first-level cache when they are read again.
    :func:`run` copies a row's operands to the work slots before it writes its result, so a
    result may take its own operand's slot.
    """
    def operands(row):
        return (row[2], row[3]) if row[0] in _TWO_OPERANDS else (row[2],)

    last = {}
    for i, row in enumerate(rows):
        for a in operands(row):
            last[a] = i
    for slot in out.values():
        last[slot] = len(rows)
    where = {k: k for k in range(len(INPUTS))}
    free, n_slots, new = [], len(INPUTS), []
    for i, row in enumerate(rows):
        a = [where[x] for x in operands(row)]
        for x in set(operands(row)):
            if x >= len(INPUTS) and last[x] == i:
                free.append(where[x])
        if free:
            where[row[1]] = free.pop()
        else:
            where[row[1]], n_slots = n_slots, n_slots + 1
        new.append((row[0], where[row[1]], a[0], a[1] if len(a) == 2 else row[3]))
    return Tape(np.array(new, dtype=np.int64).reshape(-1, 4), n_slots,
                np.array([where[out[k]] if k in out else 0 for k in OUTPUTS], dtype=np.int64))


class Tape:
    """A tape's rows (n, 4), the scratch slots it needs (a scratch is ``n_slots * DUAL`` doubles),
    and the slots of :data:`OUTPUTS`."""

    def __init__(self, rows, n_slots, outputs):
        self.rows, self.n_slots, self.outputs = rows, n_slots, outputs


# --- filling the inputs ---------------------------------------------------------------------------
@njit(**OPTS)
def fill_pose(S, l, cell, dseed):
    """Lane l's angles over its cell (degrees): cos and sin of φ1 = −q_MCP, φ2 = −(q_MCP + q_PIP), q_PIP."""
    d2r = math.pi / 180.0
    m_c, m_r = (0.5 * (cell[0] + cell[1])) * d2r, (0.5 * (cell[1] - cell[0])) * d2r
    p_c, p_r = (0.5 * (cell[2] + cell[3])) * d2r, (0.5 * (cell[3] - cell[2])) * d2r
    c, s = cos_sin(angle(-m_c, -m_r, 0.0, dseed[0]))
    _put(S, COS1, l, c)
    _put(S, COS1 + 1, l, s)
    c, s = cos_sin(angle(-(m_c + p_c), -m_r, -p_r, dseed[1]))
    _put(S, COS2, l, c)
    _put(S, COS2 + 1, l, s)
    c, s = cos_sin(angle(p_c, 0.0, p_r, dseed[2]))
    _put(S, COSP, l, c)
    _put(S, COSP + 1, l, s)


#: The values of a cell's pose inputs (slots cos1 … sinP, contiguous): 6 duals of 3 forms.
POSE_VALUES = (COSP + 2 - COS1) * 3 * 7


@njit(**OPTS)
def pose_table(cells, dseed):
    """Row i: what :func:`fill_pose` puts in a lane for cells[i], so that cells every design
    encloses (the first cover) are filled by a copy (:func:`copy_pose`), bit for bit the same."""
    S = np.zeros((COSP + 2) * DUAL)
    table = np.empty((cells.shape[0], POSE_VALUES))
    for i in range(cells.shape[0]):
        fill_pose(S, 0, cells[i], dseed)
        j = 0
        for slot in range(COS1, COSP + 2):
            for k in range(3):
                for c in range(7):
                    table[i, j] = S[slot * DUAL + k * FORM + c * LANES]
                    j += 1
    return table


@njit(**OPTS)
def copy_pose(S, l, row):
    """Lane l's pose inputs from a row of :func:`pose_table`."""
    j = 0
    for slot in range(COS1, COSP + 2):
        for k in range(3):
            for c in range(7):
                S[slot * DUAL + k * FORM + c * LANES + l] = row[j]
                j += 1


@njit(**OPTS)
def fill_design(S, l, x, k, Lp, mv):
    """Lane l's design: its lengths, Lp, the model's points, its constants k (:func:`.numba_enclosure._constants`)."""
    _put(S, BC, l, const(x[0]))
    _put(S, CD, l, const(x[1]))
    _put(S, CI, l, const(x[7]))
    _put(S, LP, l, const(Lp))
    _put(S, HX, l, const(mv[4]))
    _put(S, HY, l, const(mv[5]))
    _put(S, OHX, l, const(mv[4] - mv[2]))
    _put(S, OHY, l, const(mv[5] - mv[3]))
    for j in range(DESIGN_ROWS.shape[0]):
        _put(S, DESIGN_ROWS[j, 0], l, _unpair(k[DESIGN_ROWS[j, 1]]))
    factors = (-mv[0], mv[1], mv[0], mv[7], mv[8], mv[9], 0.5, Lp)
    R = _at(SCALES)
    for f in range(len(FACTORS)):
        S[R + uint64(f * LANES + l)] = factors[f]


# --- what the bisection asks of a batch -----------------------------------------------------------
@njit(**FORM_OPTS)
def _constant_form(k, row):
    """The value form (c, 0, 0, 0, 0, 0, e) of the design's constant ``row`` (as ``_unpair(k[row])[0]``,
    without making a view of k on the per-cell path)."""
    return (k[row, 0], 0.0, 0.0, 0.0, 0.0, 0.0, k[row, 1])


@njit(**OPTS)
def judge_lane(S, l, k, outs, limits, threshold, torque, actuator, holds, fails, deficit, sense, i):
    """Every constraint on lane l's cell after :func:`run`, into row i (as :func:`.constraints.constraint_status`).

    The value forms of the closures and windows; the ratio on the two partials of l_OA
    (``torque``) or of ψ; μ_A from the value forms of the actuator's vectors (``actuator``).
    """
    u = uint64(l)
    s = (fmul(_get(S, _at(outs[0]), 0, u), _constant_form(k, I_INV_BK2)),
         fmul(_get(S, _at(outs[1]), 0, u), _constant_form(k, I_INV_RHO2)),
         fmul(_get(S, _at(outs[2]), 0, u), _constant_form(k, I_INV_GF2)))
    for j in range(3):
        lo, hi = frange_lo(s[j]), frange_hi(s[j])
        _judge(lo, hi, True, holds, fails, deficit, i, j)
        _judge(_down(lo - threshold), _up(hi - threshold), False, holds, fails, deficit, i, 8 + j)
    for j in range(2):
        c = _get(S, _at(outs[3 + j]), 0, u)
        lo, hi = frange_lo(c), frange_hi(c)
        low, high = limits[2 * j], limits[2 * j + 1]
        _judge(_down(lo - low), _up(hi - low), False, holds, fails, deficit, i, 3 + 2 * j)
        _judge(_down(high - hi), _up(high - lo), False, holds, fails, deficit, i, 4 + 2 * j)
    if torque:
        l_OA = _at(outs[12])
        _judge_ratio(_get(S, l_OA, 1, u), _get(S, l_OA, 2, u), holds, fails, deficit, sense, i, 7)
    if actuator:
        oax, oay = _get(S, _at(outs[9]), 0, u), _get(S, _at(outs[10]), 0, u)
        ahx, ahy = _get(S, _at(outs[7]), 0, u), _get(S, _at(outs[8]), 0, u)
        cross = fadd(fmul(oax, ahy), fneg(fmul(oay, ahx)))
        sA = fmul(fmul(cross, cross), fapply(fmul(_get(S, _at(outs[11]), 0, u), _constant_form(k, I_AH2)),
                                             RECIP[0], RECIP[1]))
        _judge(_down(frange_lo(sA) - threshold), _up(frange_hi(sA) - threshold), False, holds, fails, deficit, i, 11)
    if not torque:
        psi = _psi(_dual(S, outs[5], l), _dual(S, outs[6], l))
        _judge_ratio(psi[1], psi[2], holds, fails, deficit, sense, i, 7)


@njit(**OPTS)
def judge_cells_of_one_design(S, rows, outs, k, cells, origin, poses, at, count, dseed, limits, threshold, torque,
                              actuator, holds, fails, deficit, sense, first_row):
    """Cells ``cells[at[0:count]]`` of the design whose inputs :func:`fill_design` put in every lane,
    in batches of LANES, into rows first_row, first_row + 1, … (the last batch's spare lanes
    repeat its last cell).  A cell i with origin[i] ≥ 0 takes its pose inputs from row
    origin[i] of ``poses`` (:func:`pose_table`), any other computes them."""
    for b in range(0, count, LANES):
        m = min(LANES, count - b)
        for l in range(LANES):
            i = at[b + min(l, m - 1)]
            if origin[i] >= 0:
                copy_pose(S, l, poses[origin[i]])
            else:
                fill_pose(S, l, cells[i], dseed)
        run(S, rows)
        for l in range(m):
            judge_lane(S, l, k, outs, limits, threshold, torque, actuator, holds, fails, deficit, sense,
                       first_row + b + l)


#: Batches per chunk of :func:`judge_cells` and :func:`enclose_cells` (each chunk fills one scratch).
CHUNK = 64


@njit(**OPTS)
def _fill_batch(S, first, m, designs, consts, lps, owner, cells, mv, dseed):
    """Lanes 0 … LANES−1 get cells first, first + 1, … (the spare lanes of a last batch repeat its last cell)."""
    for l in range(LANES):
        i = first + min(l, m - 1)
        d = owner[i]
        fill_design(S, l, designs[d], consts[d], lps[d], mv)
        fill_pose(S, l, cells[i], dseed)


@njit(parallel=True, **OPTS)
def judge_cells(designs, consts, owner, cells, mv, lps, dseed, limits, threshold, torque, actuator, rows, n_slots,
                outs, holds, fails, deficit, sense):
    """Every cell i for design owner[i], LANES cells a batch (each lane its own design)."""
    n = cells.shape[0]
    n_batches = (n + LANES - 1) // LANES
    for c in prange((n_batches + CHUNK - 1) // CHUNK):
        S = np.zeros(n_slots * DUAL)
        for b in range(c * CHUNK, min(n_batches, (c + 1) * CHUNK)):
            first, m = b * LANES, min(LANES, n - b * LANES)
            _fill_batch(S, first, m, designs, consts, lps, owner, cells, mv, dseed)
            run(S, rows)
            for l in range(m):
                judge_lane(S, l, consts[owner[first + l]], outs, limits, threshold, torque, actuator, holds, fails,
                           deficit, sense, first + l)


@njit(parallel=True, **OPTS)
def enclose_cells(designs, consts, cells, mv, lps, dseed, rows, n_slots, outs, out):
    """The forms of every quantity of :data:`.numba_enclosure.QUANTITIES` over cell i of design i into out[i]."""
    n = cells.shape[0]
    n_batches = (n + LANES - 1) // LANES
    own = np.arange(n)
    for c in prange((n_batches + CHUNK - 1) // CHUNK):
        S = np.zeros(n_slots * DUAL)
        for b in range(c * CHUNK, min(n_batches, (c + 1) * CHUNK)):
            first, m = b * LANES, min(LANES, n - b * LANES)
            _fill_batch(S, first, m, designs, consts, lps, own, cells, mv, dseed)
            run(S, rows)
            for l in range(m):
                i = first + l
                for q, slot in enumerate((outs[13], outs[14], outs[15], outs[16], outs[3], outs[4], outs[12])):
                    d = _dual(S, slot, l)
                    for f in range(3):
                        for k in range(7):
                            out[i, q, f, k] = d[f][k]
                psi = _psi(_dual(S, outs[5], l), _dual(S, outs[6], l))
                for f in range(3):
                    for k in range(7):
                        out[i, 7, f, k] = psi[f][k]
