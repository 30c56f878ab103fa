"""Closed-form loop closure of the U-HEx linkage (spec: "Construction, in order").

For designs × poses the construction places every point of the mechanism, solves
the unknowns (l_OA, q_O, q_A, q_B, q_G, q_D, c1, c2) in closed form and carries
their exact derivatives with respect to (q_MCP, q_PIP) as dual numbers.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .constants import ModelConstants
from .design import INDEX
from .dual import Dual, Vec, normal, sqrt_clamped, unit

#: The three square roots of the construction; a negative argument = the loop does not close.
CLOSURE_STEPS = ("crank_KB", "slider_J", "bellcrank_G")


@dataclass
class Linkage:
    """Every point and unknown of the mechanism, shape (designs, poses) per coordinate."""

    points: dict[str, Vec]
    c1: Dual
    c2: Dual
    l_OA: Dual
    q_O: Dual
    q_A: Dual
    q_B: Dual
    q_G: Dual
    q_D: Dual
    deficit: np.ndarray  # (designs, poses, 3): √ of how negative each root argument was (mm)

    @property
    def closed(self) -> np.ndarray:
        return np.all(self.deficit == 0.0, axis=-1)

    def unknowns(self) -> np.ndarray:
        """(designs, poses, 8): l_OA, q_O, q_A, q_B, q_G, q_D, c1, c2 (the paper's unknowns)."""
        return np.stack([u.v for u in (self.l_OA, self.q_O, self.q_A, self.q_B,
                                       self.q_G, self.q_D, self.c1, self.c2)], axis=-1)


def _param(designs: np.ndarray, name: str) -> np.ndarray:
    return designs[:, INDEX[name]][:, None]  # (N, 1): broadcast over poses


def construct(designs: np.ndarray, poses: np.ndarray, model: ModelConstants, lengths=None, *,
              derivatives: bool = True) -> Linkage:
    """Place the linkage for ``designs`` (N, 9) at ``poses`` (P, 2) [rad].

    ``lengths``: optional per-design phalanx lengths ``(Lp, Lm)``, each (N,), in place of the
    model's (a finger population, :mod:`uhex.model.fingers`).  ``derivatives=False``: the
    positions and unknowns only (duals without seeds: the same values, ≈ 6× faster).
    """
    designs = np.atleast_2d(np.asarray(designs, dtype=float))
    Lp, Lm = (model.Lp, model.Lm) if lengths is None else (np.asarray(x, dtype=float)[:, None] for x in lengths)
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    n, p = designs.shape[0], poses.shape[0]
    shape = (n, p)
    BC, CD, DE, EF, FG, GH, BK, CI, EJ = (_param(designs, v) for v in INDEX)
    sigma1, sigma2, sigma3, sigma4 = model.sigma

    seeds = 2 if derivatives else 0

    def const(x):
        return Dual(np.broadcast_to(np.asarray(x, dtype=float), shape).copy(), np.zeros(shape + (seeds,)))

    def fixed(point):
        return Vec(const(point[0]), const(point[1]))

    # Phalanx directions and their seeds: dφ1/dq = (−1, 0), dφ2/dq = (−1, −1).
    q_mcp = np.broadcast_to(poses[:, 0], shape)
    q_pip = np.broadcast_to(poses[:, 1], shape)
    phi1 = Dual(-q_mcp, np.broadcast_to(np.array([-1.0, 0.0])[:seeds], shape + (seeds,)).copy())
    phi2 = Dual(-(q_mcp + q_pip), np.broadcast_to(np.array([-1.0, -1.0])[:seeds], shape + (seeds,)).copy())
    e1, n1, e2 = unit(phi1), normal(phi1), unit(phi2)
    M = fixed((0.0, 0.0))
    K, O, H = fixed(model.K), fixed(model.O), fixed(model.H)

    # 1. Finger: PIP centre.
    P = M + e1.scale(Lp)

    # 3. Crank K–B: |s·e1 + w| = BK with w = CI·n1 − K, s = c1 − BC.
    w = n1.scale(CI) - K
    b = w.dot(e1)
    root1, deficit1 = sqrt_clamped(b * b - (w.norm2() - BK * BK))
    s = -b + root1 * sigma1
    c1 = s + BC

    # 2. Proximal slider body (prismatic at I).
    I = M + e1.scale(c1)
    C = I + n1.scale(CI)
    B = C - e1.scale(BC)
    D = C + e1.scale(CD)
    q_B = (B - K).angle()

    # 4. Middle slider body: J = P + c2·e2 with |J − D| = ρ.
    rho2 = DE * DE + EJ * EJ
    w = P - D
    b = w.dot(e2)
    root2, deficit2 = sqrt_clamped(b * b - (w.norm2() - rho2))
    c2 = -b + root2 * sigma2
    J = P + e2.scale(c2)
    q_D = (J - D).angle() - np.arctan2(-EJ, DE)
    eD, nD = unit(q_D), normal(q_D)
    E = D + eD.scale(DE)
    F = E + nD.scale(EF)

    # 5. Bell crank at H and coupler G–F: circles (H, GH) ∩ (F, FG) on side σ3.
    d = F - H
    dist2 = d.norm2()
    dist2_safe = Dual(np.where(dist2.v > 0, dist2.v, 1.0), dist2.d)
    dist, _ = sqrt_clamped(dist2_safe)
    u = d.scale(1.0 / dist)
    a = (dist2 + GH * GH - FG * FG) / (dist * 2.0)
    root3, deficit3 = sqrt_clamped(GH * GH - a * a)
    deficit3 = np.where(dist2.v > 0, deficit3, np.maximum(deficit3, GH))  # H = F: not closed
    G = H + u.scale(a) + u.left_normal().scale(root3 * sigma3)
    q_G = (F - G).angle()
    q_A = (G - H).angle() - sigma4 * np.pi / 2.0
    A = H + unit(q_A).scale(model.AH)

    # 6. Actuator O–A.
    OA = A - O
    l_OA, _ = sqrt_clamped(OA.norm2())
    q_O = OA.angle()

    points = dict(M=M, P=P, K=K, O=O, H=H, I=I, C=C, B=B, D=D, J=J, E=E, F=F, G=G, A=A,
                  T=P + e2.scale(Lm))  # T: fingertip (end of the middle phalanx)
    return Linkage(points=points, c1=c1, c2=c2, l_OA=l_OA, q_O=q_O, q_A=q_A, q_B=q_B,
                   q_G=q_G, q_D=q_D, deficit=np.stack([deficit1, deficit2, deficit3], axis=-1))
