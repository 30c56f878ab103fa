"""Certified bounds of a pose function's minimum over the continuous motion (branch and bound).

For a quantity f(design, pose) with enclosures over cells, :func:`minimum_over_motion`
returns per design a certified lower bound L and an attained upper bound U of min f over the
pose domain (U is the enclosure's upper end at a pose of some cell: its centre, or the corner
towards which f's linear part decreases; so a pose with f ≤ U exists):
L ≤ min f ≤ U.  Cells whose lower bound is already ≥ U − tol are not refined; the others
are bisected down to ``min_cell_deg``, or until the design has used ``max_cells`` cells (a
design whose loop opens over a region cannot settle there: its cells stop at the cap, and
their unknown lower bound, −∞, becomes L).  The maximum is −minimum(−f).
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from ..model.constants import ModelConstants
from .cells import cell_size, centres, domain_cells, split
from .check import BATCH, MAX_CELLS, encloser

#: The first cover's largest cell (degrees): the paper's sweep step.  The certificate starts
#: finer (:data:`.check.FIRST_CELL_DEG`); the bounds keep 10°, with which the certified
#: formulation's stored windows and μ_min were derived.
INITIAL_CELL_DEG = 10.0
#: f over each cell from the enclosures of the construction: (lo, hi, slope_MCP, slope_PIP)
#: arrays — the enclosure and the signs of f's linear part along q_MCP and q_PIP.
Quantity = Callable[[dict], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]


def _bounds(designs, cells, model, quantity: Quantity):
    out = [[], [], [], []]
    enclose = encloser()
    for s in range(0, len(cells), BATCH):
        for acc, part in zip(out, quantity(enclose(designs[s:s + BATCH], cells[s:s + BATCH], model))):
            acc.append(part)
    return tuple(np.concatenate(a) for a in out)


def _downhill_corner(cells, gm, gp):
    """The corner of each cell towards which f's linear part decreases, as a degenerate cell."""
    qm = np.where(gm > 0, cells[:, 0], cells[:, 1])
    qp = np.where(gp > 0, cells[:, 2], cells[:, 3])
    return np.stack([qm, qm, qp, qp], axis=1)


def minimum_over_motion(designs, model: ModelConstants, quantity: Quantity, *, tol: float,
                        min_cell_deg: float = 0.01, initial_cell_deg: float = INITIAL_CELL_DEG,
                        max_cells: int = MAX_CELLS):
    """(L, U, pose_deg): certified lower bound, attained upper bound and the pose attaining U.

    A NaN lower bound on a cell (f not enclosed there, e.g. the loop may open) counts as −∞.
    """
    designs = np.atleast_2d(np.asarray(designs, dtype=float))
    n = len(designs)
    start = domain_cells(model, initial_cell_deg)
    owner = np.repeat(np.arange(n), len(start))
    cells = np.tile(start, (n, 1))
    upper = np.full(n, np.inf)
    lower = np.full(n, np.inf)
    pose = np.full((n, 2), np.nan)
    used = np.zeros(n, np.int64)
    while len(owner):
        np.add.at(used, owner, 1)
        lo, _, gm, gp = _bounds(designs[owner], cells, model, quantity)
        lo = np.where(np.isnan(lo), -np.inf, lo)
        mid, corner = centres(cells), _downhill_corner(cells, gm, gp)
        at_mid = _bounds(designs[owner], mid, model, quantity)[1]
        at_corner = _bounds(designs[owner], corner, model, quantity)[1]
        use_corner = at_corner < at_mid
        mid = np.where(use_corner[:, None], corner, mid)
        c_hi = np.where(np.isnan(at_mid), np.inf, np.fmin(at_mid, at_corner))
        order = np.lexsort((c_hi, owner))
        first = order[np.r_[True, owner[order][1:] != owner[order][:-1]]]
        better = c_hi[first] < upper[owner[first]]
        upper[owner[first[better]]] = c_hi[first[better]]
        pose[owner[first[better]]] = mid[first[better]][:, [0, 2]]
        settled = lo >= upper[owner] - tol
        finest = cell_size(cells) <= min_cell_deg * (1 + 1e-9)
        stop = settled | finest | (used[owner] >= max_cells)
        np.minimum.at(lower, owner[stop], lo[stop])
        kids, k = split(cells[~stop], model.sweep_mode)
        owner, cells = np.repeat(owner[~stop], k), kids
    return np.minimum(lower, upper), upper, pose
