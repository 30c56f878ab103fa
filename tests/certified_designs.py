"""Designs for the certified-check tests: final populations, top grid points, boundary designs.

Every helper is deterministic (seeded).  Designs are full 9-vectors (BC … EJ, mm).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from pymoo.algorithms.soo.nonconvex.de import DE
from pymoo.optimize import minimize

from uhex import evaluate
from uhex.model import load_model
from uhex.optimisers.bbbc import BBBC
from uhex.optimisers.ga import PaperGA
from uhex.problem.problem import UHexProblem
from uhex.problem.spaces import get_space

#: The earlier calibration, made without a transmission requirement (``uhex calibrate --seed 0``
#: before the shipped model's ``--min-transmission 16``; docs/calibration.md).  Issue 9's artefacts
#: and its measured figures are of this model, so the tests that check them load it.
EARLIER = Path(__file__).resolve().parents[1] / "src" / "uhex" / "model" / "data" / "earlier"
EARLIER_MODEL_FILE = str(EARLIER / "uhex-mu0.toml")
EARLIER_FORMULATIONS = str(EARLIER / "uhex-mu0-formulations.toml")
EARLIER_MODEL = load_model(EARLIER_MODEL_FILE)

#: Sampled-feasible on the earlier model at 1,154 N·mm; its |τ| comes from μ_G = 0.8° at the closed pose.
ARTEFACT_1154 = {"BC": 44.76381919859862, "CD": 10.211116193245626, "DE": 28.861484750737457,
                 "EF": 50.313835354056735, "FG": 20.117439885355143, "GH": 66.18783568731111}
#: The same as ``--design`` tokens of the CLI.
ARTEFACT_1154_TOKENS = [f"{k}={v!r}" for k, v in ARTEFACT_1154.items()]

#: Sampled-feasible designs of a certified GA run (experiment 2, seed 1, shipped model) whose
#: actuator passes a dead point (μ_A = 0) inside the motion: there both torques vanish and
#: reverse sign, so the strict torque ratio fails on a curve, which no cell can enclose.
DEAD_POINT_DESIGNS = np.array([
    [59.753658, 14.459009, 27.595669, 15.0, 47.567045, 71.565542, 39.944233, 12.422003, 23.331751],
    [45.866111, 17.909058, 23.693823, 23.759218, 56.0, 72.607466, 26.550909, 13.732965, 20.0],
    [50.234332, 12.905415, 24.591251, 17.59333, 56.0, 75.979051, 31.876225, 14.270155, 29.657924]])


def final_populations(space: str, seeds, pop_size: int, n_gen: int) -> np.ndarray:
    """The final populations of GA, BB-BC and DE runs on ``space`` (full designs)."""
    problem = UHexProblem(space)
    out = []
    for seed in seeds:
        for algo in (PaperGA(pop_size=pop_size, n_gen=n_gen), BBBC(pop_size=pop_size, n_gen=n_gen),
                     DE(pop_size=pop_size)):
            res = minimize(problem, algo, ("n_gen", n_gen), seed=seed, verbose=False)
            out.append(problem.space.full(res.pop.get("X")))
    return np.vstack(out)


def random_designs(space: str, n: int, seed: int) -> np.ndarray:
    s = get_space(space)
    x = s.lower + (s.upper - s.lower) * np.random.default_rng(seed).random((n, s.n_var))
    return s.full(x)


def top_grid_points(space: str, n: int, step: float = 4.0) -> np.ndarray:
    """The ``n`` best sampled-feasible designs of a coarse grid of ``space`` (by magnitude)."""
    s = get_space(space)
    axes = [np.arange(lo, hi + 1e-9, step) for lo, hi in zip(s.lower, s.upper)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, s.n_var)
    full = s.full(grid)
    ev = evaluate(full)
    ok = np.flatnonzero(ev.feasible)
    return full[ok[np.argsort(-ev.magnitude[ok])[:n]]]


def boundary_designs(inside: np.ndarray, outside: np.ndarray, steps: int = 12) -> np.ndarray:
    """Bisect each pair (sampled-feasible, sampled-infeasible) towards the feasibility boundary.

    Returns the last sampled-feasible point of each pair: a design just inside the boundary.
    """
    a, b = inside.copy(), outside.copy()
    for _ in range(steps):
        mid = 0.5 * (a + b)
        ok = evaluate(mid).feasible
        a[ok], b[~ok] = mid[ok], mid[~ok]
    return a


def candidates(n_random: int, pop_size: int, n_gen: int, seeds, n_grid: int, seed: int = 0) -> np.ndarray:
    """Sampled-feasible designs from every source the issue names, both spaces."""
    parts = []
    for space in ("experiment1", "experiment2"):
        parts.append(final_populations(space, seeds, pop_size, n_gen))
        rnd = random_designs(space, n_random, seed)
        ev = evaluate(rnd)
        inside, outside = rnd[ev.feasible], rnd[~ev.feasible]
        m = min(len(inside), len(outside))
        parts += [inside, boundary_designs(inside[:m], outside[:m])]
    parts.append(top_grid_points("experiment1", n_grid))
    designs = np.vstack(parts)
    return designs[evaluate(designs).feasible]
