"""The adaptive bisection of :func:`uhex.certify.check._bisect`, compiled: one design per thread.

The numpy loop runs every design's rounds together and pays Python's overhead at every round
(357 rounds in a certified GA run) and the compiled cell kernel's thread start-up on ever
smaller batches.  A design's rounds depend on no other design, so here each design runs its
own rounds to the end on one thread (slices of the designs on Python threads), with the same rounds as the
numpy loop: the same cells in the same order, the same cell kernel
(:mod:`.numba_lanes`, a round's cells in batches of its lanes), the same sums in the same order.  The result is
therefore the numpy loop's field by field, whatever the number of threads (the tests hold it
to that).
"""
from __future__ import annotations

import functools
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import njit

from ..model.constants import ModelConstants
from .numba_enclosure import OPTS, STATUS, _seed_partials, constants_of_rows, judged, model_vector, window_limits
from .numba_lanes import DUAL, LANES, construction, fill_design, judge_cells_of_one_design, pose_table

#: The kind of a design's outcome in :func:`bisect` (NONE: certified).
NONE, FAILS, UNDECIDED = 0, 1, 2
#: The torque ratio's column of :data:`.numba_enclosure.STATUS`.
RATIO = STATUS.index("torque_ratio")


@njit(**OPTS)
def _size(c):
    return max(c[1] - c[0], c[3] - c[2])


@njit(**OPTS)
def _share(c, grid, m_max, p_max):
    """As :func:`.cells.cell_area_fraction`."""
    if grid:
        return (c[1] - c[0]) * (c[3] - c[2]) / (m_max * p_max)
    return _size(c) / max(m_max, p_max)


@njit(**OPTS)
def _put(out, row, a, b, lo, hi):
    out[row, 0], out[row, 1], out[row, 2], out[row, 3] = a, b, lo, hi


@njit(**OPTS)
def _put_kids(c, grid, out, at):
    """The children of cell c into out[at:], as :func:`.cells.split`; returns the next free row."""
    a, b, lo, hi = c[0], c[1], c[2], c[3]
    m_mid, p_mid = 0.5 * (a + b), 0.5 * (lo + hi)
    if not grid:
        _put(out, at, a, m_mid, lo, p_mid)
        _put(out, at + 1, m_mid, b, p_mid, hi)
        return at + 2
    _put(out, at, a, m_mid, lo, p_mid)
    _put(out, at + 1, m_mid, b, lo, p_mid)
    _put(out, at + 2, a, m_mid, p_mid, hi)
    _put(out, at + 3, m_mid, b, p_mid, hi)
    return at + 4


@njit(**OPTS)
def _hull(a, b, out):
    """The smallest cell holding cells a and b, into out."""
    out[0], out[1], out[2], out[3] = min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3])


@njit(**OPTS)
def _design(x, k, Lp, start, poses, mv, dseed, limits, threshold, torque, actuator, columns, grid, m_max, p_max,
            min_cell, max_cells, per_round, reversal, tape, n_slots, outs, out_cell, out_pose, out_col):
    """One design's bisection; returns (kind, cells enclosed, measure) and fills out_*.

    ``poses``: the pose inputs of the ``start`` cells (:func:`.numba_lanes.pose_table`), the
    same for every design; a pool cell's origin is its row there, −1 for a child.
    """
    n_col = len(STATUS)
    scratch = np.zeros(n_slots * DUAL)   # the tape's slots; every lane holds this design
    for lane in range(LANES):
        fill_design(scratch, lane, x, k, Lp, mv)
    pool = start.copy()
    n = start.shape[0]
    origin = np.arange(n)
    holds = np.zeros((n, n_col), np.bool_)
    fails = np.zeros((n, n_col), np.bool_)
    deficit = np.zeros((n, n_col))
    sense = np.zeros(n)
    centre = np.zeros((1, 4))
    used = 0
    # Cells held with τ_PIP > 0 and < 0 so far: their measure (share × depth) and the last one.
    held_pos, held_neg = 0.0, 0.0
    seen_pos, seen_neg = False, False
    last_pos, last_neg = np.zeros(4), np.zeros(4)
    while n > 0:
        # This round: the quota smallest pending cells (stable), enclosed in pool order.
        sizes = np.empty(n)
        for i in range(n):
            sizes[i] = _size(pool[i])
        order = np.argsort(sizes, kind="mergesort")
        m = min(max(per_round, (n + 1) // 2), n)
        now = np.zeros(n, np.bool_)
        for r in range(m):
            now[order[r]] = True
        if holds.shape[0] < m:
            holds = np.zeros((m, n_col), np.bool_)
            fails = np.zeros((m, n_col), np.bool_)
            deficit = np.zeros((m, n_col))
            sense = np.zeros(m)
        rows = np.empty(m, np.int64)
        j = 0
        for i in range(n):
            if now[i]:
                rows[j] = i
                j += 1
        judge_cells_of_one_design(scratch, tape, outs, k, pool, origin, poses, rows, m, dseed, limits, threshold,
                                  torque, actuator, holds, fails, deficit, sense, 0)
        used += m
        # Which cells hold, fail, or stay undecided (bad: failing, or undecided at the limit).
        any_bad = False
        measure = 0.0
        first_bad, first_fail = -1, -1
        undecided = np.zeros(m, np.bool_)
        for j in range(m):
            all_hold, any_fail, dsum = True, False, 0.0
            for c in columns:
                all_hold = all_hold and holds[j, c]
                any_fail = any_fail or fails[j, c]
                dsum = dsum + deficit[j, c]
            small = _size(pool[rows[j]]) <= min_cell * (1 + 1e-9)
            bad = any_fail or ((not all_hold) and (small or used > max_cells))
            if bad:
                measure = measure + _share(pool[rows[j]], grid, m_max, p_max) * dsum
                if not any_bad:
                    first_bad = j
                any_bad = True
                if any_fail and first_fail < 0:
                    first_fail = j
            undecided[j] = not all_hold
            if all_hold and sense[j] > 0.0:
                held_pos = held_pos + _share(pool[rows[j]], grid, m_max, p_max) * sense[j]
                seen_pos = True
                last_pos[:] = pool[rows[j]]
            elif all_hold and sense[j] < 0.0:
                held_neg = held_neg + _share(pool[rows[j]], grid, m_max, p_max) * -sense[j]
                seen_neg = True
                last_neg[:] = pool[rows[j]]
        reversed_ = reversal and seen_pos and seen_neg
        if reversed_:
            measure = measure + min(held_pos, held_neg)
        if any_bad or reversed_:
            r = first_fail if first_fail >= 0 else first_bad
            if first_fail >= 0:
                box = pool[rows[r]]
                for q in range(4):
                    out_cell[q] = box[q]
                out_col[0] = _first(columns, fails[r], True)
                out_pose[0], out_pose[1] = 0.5 * (box[0] + box[1]), 0.5 * (box[2] + box[3])
                return FAILS, used, measure
            if reversed_:
                _hull(last_pos, last_neg, out_cell)
                out_col[0] = RATIO
                return FAILS, used, measure
            box = pool[rows[r]]
            for q in range(4):
                out_cell[q] = box[q]
            out_col[0] = _first(columns, holds[r], False)
            # An undecided cell at the finest size: a proven violation at its centre?
            centre[0, 0] = centre[0, 1] = 0.5 * (box[0] + box[1])
            centre[0, 2] = centre[0, 3] = 0.5 * (box[2] + box[3])
            judge_cells_of_one_design(scratch, tape, outs, k, centre, np.full(1, -1), poses, np.zeros(1, np.int64), 1,
                                      dseed, limits, threshold, torque, actuator, holds, fails, deficit, sense, 0)
            for c_ in columns:
                if fails[0, c_]:
                    out_col[1] = c_
                    out_pose[0], out_pose[1] = centre[0, 0], centre[0, 2]
                    break
            return UNDECIDED, used, measure
        # The next pool: the undecided cells' children, then the cells that waited.
        n_kids = 0
        for j in range(m):
            if undecided[j]:
                n_kids += 4 if grid else 2
        nxt = np.empty((n_kids + n - m, 4))
        nxt_origin = np.full(n_kids + n - m, -1)
        at = 0
        for j in range(m):
            if undecided[j]:
                at = _put_kids(pool[rows[j]], grid, nxt, at)
        for i in range(n):
            if not now[i]:
                for q in range(4):
                    nxt[at, q] = pool[i, q]
                nxt_origin[at] = origin[i]
                at += 1
        pool, origin, n = nxt, nxt_origin, at
    return NONE, used, 0.0


@njit(**OPTS)
def _first(columns, flags, want):
    """The first column (in ``columns`` order) whose flag is ``want``; -1 if none."""
    for c in columns:
        if flags[c] == want:
            return c
    return -1


@njit(**OPTS)
def _bisect_all(designs, consts, lps, todo, start, poses, mv, dseed, limits, threshold, torque, actuator, columns,
                grid, m_max, p_max, min_cell, max_cells, per_round, reversal, tape, n_slots, outs, kind, used, measure,
                cell, pose, col):
    """The designs ``todo`` one after another (:func:`bisect` gives each thread its own share)."""
    for t in range(len(todo)):
        d = todo[t]
        kind[t], used[t], measure[t] = _design(
            designs[d], consts[d], lps[d], start, poses, mv, dseed, limits, threshold, torque, actuator, columns, grid,
            m_max, p_max, min_cell, max_cells, per_round, reversal, tape, n_slots, outs, cell[t], pose[t], col[t])


def _on_threads(share, m: int) -> None:
    """``share(lo, hi)`` over [0, m) in slices on numba's thread count of Python threads (the
    compiled loop releases the GIL), four slices a thread, each taken when a thread is free: a
    design's outcome depends on no other's, so it is the same whichever thread runs it.  (A
    ``prange`` over the designs does the same, but its parallel wrapper adds about 7 s to the
    first compile of the certified kernels.)"""
    import numba

    threads = min(numba.get_num_threads(), m)
    if threads <= 1:
        share(0, m)
        return
    size = -(-m // (4 * threads))
    list(_thread_pool(threads).map(lambda lo: share(lo, min(m, lo + size)), range(0, m, size)))


@functools.lru_cache(maxsize=8)
def _thread_pool(threads: int) -> ThreadPoolExecutor:
    return ThreadPoolExecutor(threads, thread_name_prefix="uhex-bisect")


def bisect(designs, Lp, model: ModelConstants, options, todo, start, min_cell_deg: float, max_cells: int,
           per_round: int, reversal: bool = True):
    """Every design ``todo`` bisected from the cells ``start`` (see :func:`.check._bisect`).

    Returns per design of ``todo``: the kind of its outcome (NONE: certified; FAILS; UNDECIDED:
    undecided at the finest size or beyond ``max_cells``), the cells enclosed, the failing
    cells' measure, the reported cell (4,) and pose (2,) in degrees (NaN where none), and the
    names of the constraint reported (failing, or the first undecided) and, for UNDECIDED, of
    the first one that fails at the cell's centre ("" if none).
    """
    _, columns, threshold, torque, actuator = judged(options)
    designs, Lp = np.ascontiguousarray(designs, dtype=float), np.ascontiguousarray(Lp, dtype=float)
    todo = np.ascontiguousarray(todo, dtype=np.int64)
    m = len(todo)
    kind, used, measure = np.zeros(m, np.int64), np.zeros(m, np.int64), np.zeros(m)
    cell, pose, col = np.full((m, 4), np.nan), np.full((m, 2), np.nan), np.full((m, 2), -1, np.int64)
    m_max, p_max = model.closed_pose_deg
    tape = construction(bool(torque), bool(actuator))
    start, dseed = np.ascontiguousarray(start, dtype=float), _seed_partials(model)
    shared = (designs, constants_of_rows(designs, model, todo), Lp)
    settings = (start, pose_table(start, dseed), model_vector(model), dseed, window_limits(model), float(threshold),
                torque, actuator, np.asarray(columns, dtype=np.int64), model.sweep_mode == "grid", float(m_max),
                float(p_max), float(min_cell_deg), int(max_cells), int(per_round), bool(reversal), tape.rows,
                tape.n_slots, tape.outputs)

    def share(lo: int, hi: int) -> None:
        _bisect_all(*shared, todo[lo:hi], *settings, kind[lo:hi], used[lo:hi], measure[lo:hi], cell[lo:hi],
                    pose[lo:hi], col[lo:hi])
    _on_threads(share, m)
    name = np.array([""] + list(STATUS), dtype=object)
    return kind, used, measure, cell, pose, name[col[:, 0] + 1], name[col[:, 1] + 1]
