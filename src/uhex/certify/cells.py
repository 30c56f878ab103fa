"""Pose cells: the continuous pose domain of the model's sweep, covered by boxes, and bisection.

A cell is a row (q_MCP lo, q_MCP hi, q_PIP lo, q_PIP hi) in degrees.  Grid mode: the
rectangle [0, q_MCP closed] × [0, q_PIP closed]; a cell splits into its four quarters.
Path mode: the straight segment from the open pose (0, 0) to the closed pose; a cell is the
bounding box of a piece of the segment (its corners lie on the segment) and splits into the
boxes of the piece's two halves.  Either way the cells cover the domain, so what holds on
every cell holds at every pose of the motion.
"""
from __future__ import annotations

import math

import numpy as np

from ..model.constants import ModelConstants

def domain_cells(model: ModelConstants, initial_deg: float) -> np.ndarray:
    """Cells covering the model's pose domain, none wider than ``initial_deg``."""
    m_max, p_max = model.closed_pose_deg
    if model.sweep_mode == "grid":
        mm = np.linspace(0.0, m_max, max(1, math.ceil(m_max / initial_deg - 1e-9)) + 1)
        pp = np.linspace(0.0, p_max, max(1, math.ceil(p_max / initial_deg - 1e-9)) + 1)
        return np.array([(a, b, c, d) for a, b in zip(mm[:-1], mm[1:]) for c, d in zip(pp[:-1], pp[1:])])
    t = np.linspace(0.0, 1.0, max(1, math.ceil(max(m_max, p_max) / initial_deg - 1e-9)) + 1)
    return np.stack([t[:-1] * m_max, t[1:] * m_max, t[:-1] * p_max, t[1:] * p_max], axis=1)


def cell_size(cells: np.ndarray) -> np.ndarray:
    """The longer side of each cell (degrees)."""
    return np.maximum(cells[:, 1] - cells[:, 0], cells[:, 3] - cells[:, 2])


def cell_area_fraction(cells: np.ndarray, model: ModelConstants) -> np.ndarray:
    """Each cell's share of the domain (area in grid mode, length along the path in path mode)."""
    m_max, p_max = model.closed_pose_deg
    if model.sweep_mode == "grid":
        return (cells[:, 1] - cells[:, 0]) * (cells[:, 3] - cells[:, 2]) / (m_max * p_max)
    return np.maximum(cells[:, 1] - cells[:, 0], cells[:, 3] - cells[:, 2]) / max(m_max, p_max)


def split(cells: np.ndarray, mode: str) -> tuple[np.ndarray, int]:
    """The children of each cell (in order, the children of a cell adjacent) and their count."""
    m_mid = 0.5 * (cells[:, 0] + cells[:, 1])
    p_mid = 0.5 * (cells[:, 2] + cells[:, 3])
    a, b, c, d = cells.T
    if mode == "grid":
        kids = [(a, m_mid, c, p_mid), (m_mid, b, c, p_mid), (a, m_mid, p_mid, d), (m_mid, b, p_mid, d)]
    else:
        kids = [(a, m_mid, c, p_mid), (m_mid, b, p_mid, d)]
    out = np.stack([np.stack(k, axis=1) for k in kids], axis=1)  # (n, kids, 4)
    return out.reshape(-1, 4), len(kids)


def centres(cells: np.ndarray) -> np.ndarray:
    """The centre pose of each cell, as a degenerate cell."""
    qm = 0.5 * (cells[:, 0] + cells[:, 1])
    qp = 0.5 * (cells[:, 2] + cells[:, 3])
    return np.stack([qm, qm, qp, qp], axis=1)
