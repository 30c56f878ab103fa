"""Multi-objective Big Bang–Big Crunch (MO-BBBC) as a pymoo ``Algorithm``.

BB-BC (Erol & Eksin 2006; the paper's Algorithm 2) alternates a *big bang* — new points
scattered around a centre with a spread that shrinks as 1/k — and a *big crunch* that
contracts the population to that centre.  With several objectives there is no single best
point, so the crunch keeps a set of centres: the elite that survives non-dominated sorting
and crowding distance (NSGA-II's survival, Deb et al. 2002), as in the multi-objective
BB-BC variants of the literature (docs/pareto.md says which ideas come from where).
Exactly what runs here:

    Input: population size n, iterations g, bang scale α, gene probability p
    E ← ∅
    for k ∈ [1, g]:
        if k = 1:  P ← n points uniform in the bounds              (the first big bang)
        else:      for each of n new points:
                     pick two centres a, b of E, each the better of two members drawn
                     uniformly at random (binary tournament: feasible first, then smaller
                     violation, then lower rank, then larger crowding distance);
                     c = w·a + (1 − w)·b, w ~ U(0, 1) per gene   (a two-point centre of mass)
                     x = c + r·α·(ub − lb)/k, r ~ N(0, 1), on each gene with probability p
                     (else x = c on that gene), clipped to the bounds
                   the last round(e·n) of them instead (objectives m = 1, 2, … in turn):
                     x = b_m + r·(ub − lb)/k, r ~ N(0, 1) on every gene, clipped, b_m the
                     best member of E for objective m (feasible first)   (BB-BC's own bang)
        evaluate P
        E ← the n survivors of E ∪ P by constrained non-dominated sorting and crowding
            distance (Deb's rules: feasible before infeasible, infeasible by violation)
    return the non-dominated feasible members of E

Defaults α = 10 and p = min(1, 3/n_var) (three genes per new point on average): with the
paper's α = 1 and every gene moved, the 1/k spread is either too wide (early) or too noisy
in every gene (late) to converge on 30-variable ZDT problems; the values were chosen on
ZDT1/ZDT2/DTLZ2 (tests/test_mobbbc.py states the budgets).  e = 0.1 (``extremes``): the
wide blended bang alone leaves each objective's end of the front under-explored (on U-HEx's
earlier model the largest |τ| of the front stayed 6–10 % below the single-objective optimum at the same
budget); a tenth of every bang spent as the paper's BB-BC around each objective's best member
brings it within 0.5 % while the test problems' hypervolumes hold
(``python benchmarks/bench_mobbbc.py``; docs/pareto.md).

``centres="front"`` runs instead the crunch and bang of NSBBBC, the non-dominated-sorting
BB-BC of a public MATLAB implementation (repository OzanKutlar/GenAlgoMatlab, folder NSBBBC;
it cites no paper): the centres are the n_c = n/10 members of E's first front with the
largest crowding distance (E's first n_c in the quality order when the front is smaller), and
each scatters n/n_c new points x = c + r·(ub − lb)/k, r ~ U(−1, 1) on every gene, clipped.
Survival is the same.  docs/pareto.md compares the two.

Deterministic for a seed: every random draw comes from the algorithm's ``random_state``.
"""
from __future__ import annotations

import numpy as np
from pymoo.core.algorithm import Algorithm
from pymoo.core.population import Population
from pymoo.operators.sampling.rnd import FloatRandomSampling
from pymoo.termination.max_gen import MaximumGenerationTermination
from pymoo.util.display.multi import MultiObjectiveOutput

from .bbbc import bang
from .deferred import SettledRankAndCrowding

#: Default bang scale α: the spread α·(ub − lb)/k covers the whole box for the first ten iterations.
ALPHA = 10.0
#: Default number of genes a bang moves per new point (each gene with probability GENES_MOVED/n_var).
GENES_MOVED = 3.0
#: Default share of each bang drawn around the objectives' best members (BB-BC's own bang, α = 1).
EXTREMES = 0.1
#: How the crunch picks its centres: "blend" (this module's, above) or "front" (NSBBBC's).
CENTRES = ("blend", "front")


def violations(pop) -> np.ndarray:
    """Each member's constraint violation, ≥ 0, NaN read as +∞."""
    cv = np.asarray(pop.get("CV"), dtype=float).reshape(len(pop), -1)[:, 0]
    return np.where(np.isnan(cv), np.inf, np.maximum(cv, 0.0))


def centre_order(pop) -> np.ndarray:
    """Position of each member in the crunch's quality order (0 = best).

    Feasible before infeasible; infeasible by violation; feasible by non-dominated rank,
    then by crowding distance (larger first).
    """
    cv = violations(pop)
    rank = np.array([np.inf if r is None else r for r in pop.get("rank")], dtype=float)
    crowd = np.array([0.0 if c is None else c for c in pop.get("crowding")], dtype=float)
    crowd = np.where(np.isnan(crowd), 0.0, crowd)
    feasible = cv <= 0
    keys = np.lexsort((-crowd, np.where(feasible, rank, 0.0), np.where(feasible, 0.0, cv), ~feasible))
    position = np.empty(len(pop), dtype=int)
    position[keys] = np.arange(len(pop))
    return position


class MOBBBC(Algorithm):
    """Multi-objective BB-BC; ``n_gen`` iterations of ``pop_size`` evaluations each."""

    def __init__(self, pop_size: int = 100, n_gen: int = 100, *, alpha: float = ALPHA, gene_prob: float | None = None,
                 centres: str = "blend", extremes: float = EXTREMES, sampling=None, output=MultiObjectiveOutput(), **kwargs):
        super().__init__(output=output, **kwargs)
        if not alpha > 0:
            raise ValueError(f"MO-BBBC needs α > 0, got {alpha!r}")
        if centres not in CENTRES:
            raise ValueError(f"MO-BBBC centres must be one of {', '.join(CENTRES)}, got {centres!r}")
        self.centres = centres
        if not 0.0 <= extremes < 1.0:
            raise ValueError(f"MO-BBBC extremes must lie in [0, 1), got {extremes!r}")
        self.extremes = float(extremes)
        self.pop_size = int(pop_size)
        self.generations = int(n_gen)
        self.alpha = float(alpha)
        self.gene_prob = gene_prob
        self.sampling = FloatRandomSampling() if sampling is None else sampling
        self.survival = SettledRankAndCrowding()   # certifies what it ranks (.deferred)
        self.termination = MaximumGenerationTermination(self.generations)
        self.params = {"pop_size": self.pop_size, "n_gen": self.generations, "alpha": self.alpha,
                       "gene_prob": self.gene_prob, "centres": self.centres, "extremes": self.extremes}

    def _initialize_infill(self):
        return self.sampling.do(self.problem, self.pop_size, random_state=self.random_state)

    def _initialize_advance(self, infills=None, **kwargs):
        self._crunch(infills)

    def _infill(self):
        if self.centres == "front":
            return self._infill_front()
        # big bang around the crunch centres; pymoo's n_iter is the current iteration k
        rng = self.random_state
        position = centre_order(self.pop)
        X = np.asarray(self.pop.get("X"), dtype=float)
        parents = []
        for _ in range(2):
            a, b = rng.integers(0, len(self.pop), size=(2, self.pop_size))
            parents.append(X[np.where(position[a] <= position[b], a, b)])
        w = rng.random((self.pop_size, X.shape[1]))
        centres = w * parents[0] + (1.0 - w) * parents[1]
        xl, xu = self.problem.bounds()
        Y = bang(centres, self.n_iter, xl, xu, self.alpha, self.pop_size, random_state=rng)
        p = self.gene_prob if self.gene_prob is not None else min(1.0, GENES_MOVED / self.problem.n_var)
        moved = rng.random(centres.shape) < p
        X = np.where(moved, Y, centres)
        return Population.new("X", self._around_extremes(X))

    def _around_extremes(self, X):
        """The last ``extremes``·n points of a bang, re-drawn as BB-BC's bang around each objective's
        best member (feasible first; the paper's best-fit crunch, α = 1, every gene), shared equally."""
        n_e = int(round(self.extremes * len(X)))
        if n_e == 0:
            return X
        rng = self.random_state
        F = np.asarray(self.pop.get("F"), dtype=float)
        cv = violations(self.pop)
        P = np.asarray(self.pop.get("X"), dtype=float)
        xl, xu = self.problem.bounds()
        best = [P[np.lexsort((F[:, m], cv))[0]] for m in range(F.shape[1])]
        owner = np.arange(n_e) % len(best)
        centres = np.stack(best)[owner]
        X = X.copy()
        X[len(X) - n_e:] = bang(centres, self.n_iter, xl, xu, 1.0, n_e, random_state=rng)
        return X

    def _infill_front(self):
        """NSBBBC's bang: n/n_c uniform points around each of the n_c least crowded first-front members."""
        rng = self.random_state
        n_c = max(1, self.pop_size // 10)
        order = np.argsort(centre_order(self.pop), kind="stable")
        C = np.asarray(self.pop.get("X"), dtype=float)[order[:n_c]]
        xl, xu = self.problem.bounds()
        k = -(-self.pop_size // n_c)
        X = np.repeat(C, k, axis=0)[:self.pop_size]
        X = X + rng.uniform(-1.0, 1.0, X.shape) * (xu - xl) / self.n_iter
        return Population.new("X", np.clip(X, xl, xu))

    def _advance(self, infills=None, **kwargs):
        self._crunch(Population.merge(self.pop, infills))

    def _crunch(self, P):
        self.pop = self.survival.do(self.problem, P, n_survive=self.pop_size, random_state=self.random_state)
