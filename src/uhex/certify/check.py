"""The certified check: does a design hold every constraint at every pose of the continuous motion?

Method (``docs/certified.md``): the sampled check first (``uhex.evaluate`` on the model's
sweep; a design that fails a sampled pose is certainly infeasible and keeps its sampled
violation).  Each sampled-feasible design is then checked on cells that cover the pose
domain: second-order Taylor enclosures of every constraint over a cell (:mod:`.enclosure`) decide
it as holding, failing or undecided (:mod:`.constraints`); undecided cells are bisected down
to ``min_cell_deg``; a cell still undecided there counts as failing.  Two cells that hold
the torque ratio with opposite signs of τ_PIP prove a failure between them (the sign
reversal of docs/certified.md).  A design is *certified* when every cell of a cover holds
every constraint.  Under a transmission constraint, a design the cells do not certify whose
μ falls below μ_min at a sampled pose fails there (a certified design cannot: the cells
cover the sampled poses); one whose μ falls below μ_min at a corner of the sweep is not
enclosed at all (the cells could not certify it, and its verdict is that sampled pose's).

The graded violation is 0 exactly when certified; for a sampled-feasible design that is not
certified it is the sum, over the failing and undecided cells of the round in which it
failed, of (cell's share of the domain) × (sum of its constraints' deficits), plus for a sign
reversal the smaller of the two signs' Σ share × |sense| over the cells held so far, and at
least ``MIN_VIOLATION``, so Deb's rules rank it after every certified design and before most
sampled-infeasible ones.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..backend import evaluate, evaluate_fingers, resolve_backend
from ..model.constants import ModelConstants, load_model
from ..model.sweep import sweep_poses
from .cells import cell_area_fraction, cell_size, centres, domain_cells, split
from .constraints import ORDER, Options, constraint_status
from .enclosure import enclose, row_lengths

#: Default finest cell (degrees): a cell still undecided at this size counts as failing.
MIN_CELL_DEG = 0.01
#: The first cover's largest cell (degrees; 12 × 13 cells over the shipped 80° × 90° grid
#: domain).  Over a 10° cell the torque ratio's enclosure of a GA design is undecided on
#: about half the cells (its remainder is third order), so most of them split into four;
#: of 6–10°, this size needs the fewest cells per run (docs/certified.md, "The first cover").
FIRST_CELL_DEG = 7.0
#: Cells a design may use before it counts as undecided (bounds the work per design).
MAX_CELLS = 200_000
#: Smallest violation of a sampled-feasible design that is not certified.
MIN_VIOLATION = 1e-9
#: Cells per design enclosed in one round (the smallest pending first).
PER_ROUND = 64
#: Rows enclosed per numpy batch (bounds the memory).
BATCH = 20_000


@dataclass
class CertifiedResult:
    """Per-design results of :func:`certify` (arrays over the designs)."""

    certified: np.ndarray
    violation: np.ndarray            # 0 exactly when certified
    sampled_feasible: np.ndarray
    sampled_violation: np.ndarray
    magnitude: np.ndarray            # |τ| at the closed pose (the objective; sampled)
    failing: np.ndarray              # name of the failing constraint, "" if certified
    proven: np.ndarray               # the failure is proven (sampled or interval), not only undecided
    cell: np.ndarray                 # (N, 4) degrees: the failing or undecided cell, or the box of a
                                     # sign reversal (NaN if none)
    pose: np.ndarray                 # (N, 2) degrees: a pose that violates (NaN if none is known)
    cells: np.ndarray                # cells enclosed per design (0 where a sampled pose of the kernel fails)

    def finger(self, f: int, n_fingers: int) -> "CertifiedResult":
        """Finger ``f``'s rows of a result over (design, finger) pairs (``certify(fingers=…)``)."""
        return CertifiedResult(**{k: v[f::n_fingers] for k, v in vars(self).items()})

    def row(self, i: int) -> dict:
        """One design's result as plain JSON-able data (no NaN)."""
        def nums(a):
            return None if np.isnan(a).any() else [float(x) for x in a]

        return {"certified": bool(self.certified[i]), "violation": float(self.violation[i]),
                "sampled_feasible": bool(self.sampled_feasible[i]),
                "magnitude": float(self.magnitude[i]) if np.isfinite(self.magnitude[i]) else None,
                "failing": str(self.failing[i]) or None, "proven": bool(self.proven[i]),
                "cell_deg": nums(self.cell[i]), "pose_deg": nums(self.pose[i]), "cells": int(self.cells[i])}


def _sampled_failure(ev, i: int) -> str:
    for name, ok in (("closure", ev.closed_ok), ("sliders", ev.sliders_ok), ("torque_ratio", ev.ratio_ok)):
        if not ok[i]:
            return name
    return "sampled"


def encloser():
    """The enclosure function of the backend in force (``UHEX_BACKEND``, as :func:`uhex.evaluate`)."""
    if resolve_backend() == "numba":
        from .numba_enclosure import enclose as compiled

        return compiled
    return enclose


def cell_judge(designs, Lp, model, options: Options, rows=None):
    """The constraint status over cells of the backend in force, for the designs (N, 9).

    Returns ``status(owner, cells)`` → dict name → (holds, fails, deficit), arrays over the
    cells, cell i belonging to design ``owner[i]`` (:func:`.constraints.constraint_status`).
    ``Lp``: each design's proximal phalanx length (N,).  ``rows``: the designs that will be
    asked about (default all; the compiled path prepares their constants once).
    """
    if resolve_backend() == "numba":
        from .numba_enclosure import status_function

        return status_function(designs, Lp, model, options, np.arange(len(designs)) if rows is None else rows)

    def reference(owner, cells):
        parts = []
        for s in range(0, len(cells), BATCH):
            rows_now = owner[s:s + BATCH]
            parts.append(constraint_status(enclose(designs[rows_now], cells[s:s + BATCH], model, Lp[rows_now]),
                                           model, options))
        return {k: tuple(np.concatenate([p[k][j] for p in parts]) for j in range(len(parts[0][k]))) for k in parts[0]}
    return reference


def certify(designs, model: ModelConstants | None = None, options: Options = Options(), *,
            min_cell_deg: float = MIN_CELL_DEG, initial_cell_deg: float = FIRST_CELL_DEG,
            max_cells: int = MAX_CELLS, fingers=None, sampled=None, sign_reversal: bool = True,
            exact_failures: bool = True) -> CertifiedResult:
    """Certify designs (N, 9) over the model's continuous pose domain (see module docstring).

    ``options``: the transmission constraint and how the torque ratio is judged (:class:`Options`).
    ``fingers``: optional phalanx lengths (Lp, Lm), each (F,): then every design is certified
    on every finger in the same vectorised passes (the sampled check by
    :func:`uhex.backend.evaluate_fingers`, the cells of all pairs enclosed together), and the
    result's rows are the N·F (design, finger) pairs, design-major (:meth:`CertifiedResult.finger`).
    ``sampled``: the sampled check of these designs (on these fingers, per finger as
    :func:`~uhex.backend.evaluate_fingers` returns it) when the caller has already made it on
    the backend in force; it is then not made again.  ``sign_reversal=False`` leaves out the
    proof by sign reversal (docs/certified.md): the same designs are certified, the others
    found failing later (for the tests that hold it to that).  ``exact_failures=False`` leaves
    out the sampled μ of the designs the cells do not certify (step 1 of the method): they are
    not certified either way, but their violation, failing constraint and pose are then the
    cells' alone (for a caller that reads only whether they are certified:
    :mod:`uhex.optimisers.deferred`).
    """
    model = model or load_model()
    designs = np.atleast_2d(np.asarray(designs, dtype=float))
    if fingers is None:
        ev, lengths = (evaluate(designs, model) if sampled is None else sampled), None
    else:
        Lp, Lm = (np.atleast_1d(np.asarray(x, dtype=float)) for x in fingers)
        ev = (evaluate_fingers(designs, Lp, Lm, model) if sampled is None else sampled).pairs()
        lengths = (np.tile(Lp, len(designs)), np.tile(Lm, len(designs)))
        designs = np.repeat(designs, len(Lp), axis=0)
    n = len(designs)
    res = CertifiedResult(
        certified=np.zeros(n, bool), violation=ev.violation.astype(float).copy(),
        sampled_feasible=ev.feasible.copy(), sampled_violation=ev.violation.copy(), magnitude=ev.magnitude,
        failing=np.full(n, "", dtype=object), proven=~ev.feasible, cell=np.full((n, 4), np.nan),
        pose=np.full((n, 2), np.nan), cells=np.zeros(n, np.int64))
    poses_deg = np.degrees(sweep_poses(model))
    for i in np.flatnonzero(~ev.feasible):
        res.failing[i] = _sampled_failure(ev, i)
        if ev.first_failure[i] >= 0:
            res.pose[i] = poses_deg[ev.first_failure[i]]
    todo = np.flatnonzero(ev.feasible)
    Lp = row_lengths(None if lengths is None else lengths[0], model, n)
    enclosed = todo
    if options.mu_min_deg > 0:
        # Where μ falls below μ_min at a corner of the sweep (the mechanism's dead points lie at
        # the open and closed poses), no cover can certify the design: it is not enclosed.
        enclosed = todo[~_sampled_transmission(designs, todo, model, options, res, lengths, _corners(model))]
    if resolve_backend() == "numba":
        _bisect_compiled(designs, Lp, enclosed, model, options, res, min_cell_deg, initial_cell_deg, max_cells,
                         sign_reversal=sign_reversal)
    else:
        status = cell_judge(designs, Lp, model, options, rows=enclosed)
        _bisect(enclosed, model, res, status, min_cell_deg, initial_cell_deg, max_cells, sign_reversal=sign_reversal)
    if options.mu_min_deg > 0 and exact_failures:
        # A certified design has μ ≥ μ_min at every pose, the sampled ones included, so only
        # the others can fail the sampled μ; where one does, that sampled pose is its verdict.
        _sampled_transmission(designs, todo[~res.certified[todo]], model, options, res, lengths)
    return res


def warm_up(model: ModelConstants | None = None) -> float:
    """Compile (or load from numba's cache) the certified check's kernels now; seconds it took.

    As :func:`uhex.backend.warm_up` for the sampled kernel, which it warms too: call it before
    timing a certified run (the kernels' types do not depend on the options, so one call
    compiles them all); 0 unless the numba backend is in force (the numpy path compiles nothing).
    The certified kernels come first, on the numpy path's sampled check: so a process that
    compiles them does not wait for the sampled kernel, which another may be compiling meanwhile.
    """
    import time

    from .. import backend
    from ..model.design import published_designs
    from ..model.evaluation import evaluate_numpy
    from ..workers import compile_lock

    if resolve_backend() != "numba":
        return 0.0
    t0 = time.perf_counter()
    model = model or load_model()
    designs = published_designs()
    with compile_lock("certified-kernels"):   # processes that start together compile them once
        certify(designs, model, Options(mu_min_deg=1.0, ratio_on="direction"), sampled=evaluate_numpy(designs, model))
    backend.warm_up(model)
    return time.perf_counter() - t0


def _bisect_compiled(designs, Lp, todo, model, options, res, min_cell_deg, initial_cell_deg, max_cells,
                     per_round=PER_ROUND, sign_reversal=True):
    """:func:`_bisect` compiled, one design per thread (:mod:`.numba_bisection`): the same result."""
    from .numba_bisection import FAILS, NONE, UNDECIDED, bisect

    kind, used, measure, cell, pose, name, at_centre = bisect(
        designs, Lp, model, options, todo, domain_cells(model, initial_cell_deg), min_cell_deg, max_cells, per_round,
        sign_reversal)
    res.cells[todo] = used
    done, failed = todo[kind == NONE], kind != NONE
    res.certified[done], res.violation[done] = True, 0.0
    rows = todo[failed]
    res.violation[rows] = np.maximum(MIN_VIOLATION, measure[failed])
    res.cell[rows], res.failing[rows] = cell[failed], name[failed]
    at_a_centre = (kind == UNDECIDED) & (at_centre != "")   # undecided, but failing at the cell's centre
    res.failing[todo[at_a_centre]] = at_centre[at_a_centre]
    proven = (kind == FAILS) | at_a_centre
    res.proven[todo[proven]] = True
    res.pose[todo[proven]] = pose[proven]


def _corners(model: ModelConstants) -> np.ndarray:
    """The sweep's poses at both ends of both joints' ranges (its four corners in grid mode, its
    two ends in path mode), radians (K, 2)."""
    poses = sweep_poses(model)
    ends = [np.isin(poses[:, j], (poses[:, j].min(), poses[:, j].max())) for j in (0, 1)]
    return poses[ends[0] & ends[1]]


def _sampled_transmission(designs, todo, model, options: Options, res, lengths=None, poses=None) -> np.ndarray:
    """Designs ``todo`` whose μ falls below μ_min at a pose of ``poses`` (default: the sweep) fail
    there (proven; no failing cell); returns which of ``todo`` do.  The angles at a pose are the
    same bits whichever other poses are sampled with it (the construction is elementwise)."""
    from .transmission import transmission_angles

    keep = np.ones(len(todo), bool)
    if not len(todo):
        return ~keep
    poses = sweep_poses(model) if poses is None else poses
    mu = transmission_angles(designs[todo], poses, model, None if lengths is None else (lengths[0][todo], lengths[1][todo]))
    mu_min_deg = options.mu_min_deg
    for x in options.mu_angles:
        low = mu[x] < mu_min_deg
        for j in np.flatnonzero(low.any(axis=1) & keep):
            i = todo[j]
            p = int(np.argmax(low[j]))
            res.failing[i], res.proven[i] = f"transmission_{x}", True
            res.pose[i] = np.degrees(poses[p])
            res.violation[i] = max(MIN_VIOLATION, float(np.sum(np.maximum(mu_min_deg - mu[x][j], 0.0))) / 90.0)
            res.cell[i] = np.nan
            keep[j] = False
    return ~keep


def _take(owner, cells, per_round):
    """This round's cells: per design the smallest pending ones, max(per_round, half its pool)."""
    order = np.lexsort((cell_size(cells), owner))
    o = owner[order]
    first = np.r_[0, np.flatnonzero(o[1:] != o[:-1]) + 1]
    count = np.diff(np.r_[first, len(o)])
    rank = np.arange(len(o)) - np.repeat(first, count)
    quota = np.repeat(np.maximum(per_round, (count + 1) // 2), count)
    now = np.zeros(len(o), bool)
    now[order[rank < quota]] = True
    return now


def _bisect(todo, model, res, status_of, min_cell_deg, initial_cell_deg, max_cells,
            per_round=PER_ROUND, sign_reversal=True):
    """The adaptive bisection over cells for the designs ``todo``; fills ``res`` in place.

    Each round encloses, per design, its smallest pending cells (at least ``per_round``, at
    least half of them; deepest first, so an undecided curve reaches the finest size, and the
    design's failure, in few rounds).  ``status_of``: :func:`cell_judge` of the designs.
    A design also fails in the round in which cells that hold the torque ratio with opposite
    senses have been seen (``sign_reversal``; docs/certified.md).  Which cells are enclosed
    in which round does not change whether a design is certified.
    """
    start = domain_cells(model, initial_cell_deg)
    owner = np.repeat(todo, len(start))
    cells = np.tile(start, (len(todo), 1))
    senses = _Senses(len(res.violation))
    while len(owner):
        now = _take(owner, cells, per_round)
        wait_owner, wait_cells = owner[~now], cells[~now]
        owner, cells = owner[now], cells[now]
        status = status_of(owner, cells)
        np.add.at(res.cells, owner, 1)
        holds = np.all([status[k][0] for k in status], axis=0)
        fails = np.any([status[k][1] for k in status], axis=0)
        deficit = np.sum([status[k][2] for k in status], axis=0)
        small = cell_size(cells) <= min_cell_deg * (1 + 1e-9)
        bad = fails | (~holds & (small | (res.cells[owner] > max_cells)))
        share = cell_area_fraction(cells, model)
        senses.add(owner[holds], cells[holds], share[holds], status["torque_ratio"][3][holds])
        reversed_ = senses.both & sign_reversal
        failed = np.unique(np.r_[owner[bad], owner[reversed_[owner]]])
        if len(failed):
            _record_failures(res, failed, owner, cells, share, status, fails, bad, deficit, status_of,
                             senses, reversed_)
        undecided = ~np.isin(owner, failed) & ~holds
        kids, k = split(cells[undecided], model.sweep_mode)
        keep = ~np.isin(wait_owner, failed)
        owner = np.concatenate([np.repeat(owner[undecided], k), wait_owner[keep]])
        cells = np.concatenate([kids, wait_cells[keep]])
    done = todo[res.failing[todo] == ""]
    res.certified[done] = True
    res.violation[done] = 0.0


class _Senses:
    """Per design, the cells seen to hold the torque ratio with τ_PIP > 0 and with τ_PIP < 0:
    their measure (Σ share × depth, in the order seen) and the last of each."""

    def __init__(self, n: int):
        self.measure = np.zeros((2, n))
        self.seen = np.zeros((2, n), bool)
        self.last = np.full((2, n, 4), np.nan)

    def add(self, owner, cells, share, sense):
        for side, rows in enumerate((sense > 0, sense < 0)):
            np.add.at(self.measure[side], owner[rows], share[rows] * np.abs(sense[rows]))
            self.seen[side, owner[rows]] = True
            o = owner[rows][::-1]
            designs, at = np.unique(o, return_index=True)
            self.last[side, designs] = cells[rows][::-1][at]

    @property
    def both(self):
        return self.seen[0] & self.seen[1]

    def hull(self, i):
        """The smallest cell holding design i's last cells of either sense."""
        (a0, b0, c0, d0), (a1, b1, c1, d1) = self.last[0, i], self.last[1, i]
        return np.array([min(a0, a1), max(b0, b1), min(c0, c1), max(d0, d1)])


def _record_failures(res, failed, owner, cells, share, status, fails, bad, deficit, status_of, senses, reversed_):
    """For each design that failed this round: its violation, failing constraint, cell and pose
    (``share``: each cell's share of the domain)."""
    weight = share * deficit
    measure = np.zeros(len(res.violation))
    np.add.at(measure, owner[bad], weight[bad])
    for i in failed:
        if reversed_[i]:
            measure[i] = measure[i] + min(senses.measure[0, i], senses.measure[1, i])
        res.violation[i] = max(MIN_VIOLATION, measure[i])
        rows = np.flatnonzero((owner == i) & bad)
        proven_rows = rows[fails[rows]]
        if reversed_[i] and not len(proven_rows):
            res.cell[i], res.failing[i], res.proven[i] = senses.hull(i), "torque_ratio", True
            continue
        r = proven_rows[0] if len(proven_rows) else rows[0]
        res.cell[i] = cells[r]
        names = [k for k in status if (status[k][1][r] if len(proven_rows) else not status[k][0][r])]
        res.failing[i] = min(names, key=lambda k: ORDER.index(k) if k in ORDER else len(ORDER))
        if len(proven_rows):
            res.proven[i] = True
            res.pose[i] = centres(cells[r:r + 1])[0, [0, 2]]
    # An undecided cell at the finest size: look for a proven violation at its centre.
    unproven = [i for i in failed if not res.proven[i]]
    if unproven:
        rows = np.array([np.flatnonzero((owner == i) & bad)[0] for i in unproven])  # (reversals are proven)
        point = status_of(owner[rows], centres(cells[rows]))
        for j, i in enumerate(unproven):
            names = [k for k in point if point[k][1][j]]
            if names:
                res.proven[i] = True
                res.failing[i] = names[0]
                res.pose[i] = centres(cells[rows[j]:rows[j] + 1])[0, [0, 2]]
