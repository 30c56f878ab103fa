"""Big Bang–Big Crunch (Erol & Eksin 2006) as a pymoo ``Algorithm`` (the paper's Algorithm 2).

    Input: population size n, number of iterations g
    P ← randomInitialization(n)
    for i ∈ [1, g]:
        if i ≠ 1:  P ← bang(cm, i)      x = cm + r·α·(ub − lb)/i,  r ~ N(0, 1) per gene, clipped
        P ← evaluation(P)
        cm ← crunch(P)                  "best_fit" (paper) or "center_of_mass" (Erol & Eksin)
    return the best solution seen

* ``best_fit`` (default; Genç et al. 2010, the paper's table): cm is the best member of P by
  Deb's rules.
* ``center_of_mass`` (the original): cm = Σ xᵢ/fᵢ / Σ 1/fᵢ over the members, f the cost to
  minimise.  Guards — if any member is feasible, only feasible members count, weighted by
  1/f when every f > 0, else by 1/(f − f_min + s) with s = f_max − f_min (costs shifted to be
  positive: the best weighs twice the worst; equal weights when all f are equal); if none is
  feasible, members are weighted by 1/violation (non-finite violations left out; if nothing is
  left, the best member by Deb's rules).
* ``alpha`` (default 1.0) scales the bang; with α = 1 the spread is Erol & Eksin's l·r/k with
  l = ub − lb.  The clipping to the bounds happens after the draw.
* ``elitism`` (default off, as the paper): after P is evaluated, if the best-so-far solution is
  better than P's best, it replaces P's worst member before the crunch (no extra evaluation).

The result (``opt``) is always the best solution seen over the whole run (Deb's rules).

Populations are :class:`~uhex.optimisers.population.ArrayPopulation` (arrays, evaluated in
one batch by :class:`~uhex.optimisers.population.BatchEvaluator`): the same values as pymoo's
populations of individuals, without one Python object per design; ``lean=False`` runs on
pymoo's (the reference, and the benchmark's "before").  Under a certified formulation the best-fit
crunch certifies members best first until it knows the best one (:mod:`.deferred`; the other
crunch and elitism read every member): the same run.
"""
from __future__ import annotations

import numpy as np
from pymoo.core.algorithm import Algorithm
from pymoo.core.population import Population
from pymoo.operators.sampling.rnd import FloatRandomSampling
from pymoo.termination.max_gen import MaximumGenerationTermination
from pymoo.util.display.single import SingleObjectiveOutput

from . import deb
from .deferred import settle, settle_all
from .paper import N_GEN, POP_SIZE
from .population import ArrayPopulation, BatchEvaluator

ALPHA = 1.0


def bang(center, k: int, xl, xu, alpha: float = ALPHA, n: int = POP_SIZE, random_state=None,
         clip: bool = True) -> np.ndarray:
    """n new points ``center + r·α·(xu − xl)/k`` (r ~ N(0,1) per gene), clipped to [xl, xu] if ``clip``."""
    rng = np.random.default_rng() if random_state is None else random_state
    center, xl, xu = (np.asarray(v, dtype=float) for v in (center, xl, xu))
    r = rng.standard_normal((n, center.shape[-1]))
    X = center + r * (alpha * (xu - xl) / k)
    return np.clip(X, xl, xu) if clip else X


def crunch_best_fit(X, F, CV) -> np.ndarray:
    """The best member by Deb's rules."""
    return np.asarray(X, dtype=float)[deb.best_index(F, CV)].copy()


def center_of_mass_weights(F, CV) -> np.ndarray:
    """Weights of the members in the center-of-mass crunch (see the module docstring)."""
    F = np.asarray(F, dtype=float).reshape(len(F), -1)[:, 0]
    CV = np.asarray(CV, dtype=float).reshape(len(CV), -1)[:, 0]
    w = np.zeros(len(F))
    feasible = deb.is_feasible(CV)
    feasible &= np.isfinite(F)
    if feasible.any():
        f = F[feasible]
        if f.min() > 0:
            w[feasible] = 1.0 / f
        else:
            spread = f.max() - f.min()
            w[feasible] = 1.0 if spread == 0 else 1.0 / (f - f.min() + spread)
        return w
    usable = np.isfinite(CV) & (CV > 0)
    if usable.any():
        w[usable] = 1.0 / CV[usable]
    return w


def crunch_center_of_mass(X, F, CV) -> np.ndarray:
    """Σ wᵢ xᵢ / Σ wᵢ with the guarded 1/f (or 1/violation) weights."""
    X = np.asarray(X, dtype=float)
    w = center_of_mass_weights(F, CV)
    if not w.sum() > 0:
        return crunch_best_fit(X, F, CV)
    return (w[:, None] * X).sum(axis=0) / w.sum()


CRUNCH = {"best_fit": crunch_best_fit, "center_of_mass": crunch_center_of_mass}
CRUNCH_METHODS = tuple(CRUNCH)


class BBBC(Algorithm):
    """Big Bang–Big Crunch; ``n_gen`` iterations of ``pop_size`` evaluations each."""

    def __init__(self, pop_size: int = POP_SIZE, n_gen: int = N_GEN, *, alpha: float = ALPHA,
                 crunch: str = "best_fit", elitism: bool = False, sampling=None,
                 output=SingleObjectiveOutput(), evaluator=None, lean: bool = True, **kwargs):
        super().__init__(output=output, evaluator=evaluator or BatchEvaluator(defer=lean), **kwargs)
        if crunch not in CRUNCH:
            raise ValueError(f"unknown crunch {crunch!r} (expected {', '.join(CRUNCH_METHODS)})")
        if not alpha > 0:
            raise ValueError(f"BB-BC needs α > 0, got {alpha!r}")
        self.pop_size = int(pop_size)
        self.generations = int(n_gen)
        self.alpha = float(alpha)
        self.crunch = crunch
        self.elitism = bool(elitism)
        self.population = ArrayPopulation.new if lean else Population.new
        self.sampling = FloatRandomSampling() if sampling is None else sampling
        self.termination = MaximumGenerationTermination(self.generations)
        self.center = None
        self.best = None  # best-so-far, a population of one
        self.params = {"pop_size": self.pop_size, "n_gen": self.generations, "alpha": self.alpha,
                       "crunch": crunch, "elitism": self.elitism}

    # --- Algorithm 2 ----------------------------------------------------------------------------
    def _initialize_infill(self):
        # i = 1: P ← randomInitialization(n), uniform in the bounds (the first big bang)
        X = self.sampling._do(self.problem, self.pop_size, random_state=self.random_state)
        return self.population("X", X)

    def _initialize_advance(self, infills=None, **kwargs):
        self._crunch(infills)

    def _infill(self):
        # i ≠ 1: P ← bang(cm, i); pymoo's n_iter is the current iteration i
        xl, xu = self.problem.bounds()
        X = bang(self.center, self.n_iter, xl, xu, self.alpha, self.pop_size, random_state=self.random_state)
        return self.population("X", X)

    def _advance(self, infills=None, **kwargs):
        self._crunch(infills)

    def _crunch(self, P):
        # (P has just been evaluated by pymoo's evaluator: P ← evaluation(P); the best-fit crunch
        # needs its best member certain, the others every member)
        settle(self.problem, P, 1 if self.crunch == "best_fit" and not self.elitism else len(P))
        F, CV = deb.f_and_cv(P)
        i_best = deb.best_index(F, CV)
        if self.best is None or deb.compare(P[i_best], self.best[0]) < 0:
            self.best = P[[i_best]]
        elif self.elitism and deb.compare(self.best[0], P[i_best]) < 0:
            worst = deb.order(F, CV)[-1]
            P[worst] = self.best[0]
            F, CV = deb.f_and_cv(P)
        self.pop = P
        # cm ← crunch(P)
        self.center = CRUNCH[self.crunch](P.get("X"), F, CV)

    def _set_optimum(self):
        self.opt = self.best

    def _finalize(self):
        settle_all(self.problem, self.pop)   # the result's population fully judged
