"""The paper's genetic algorithm (Algorithm 1 and the parameter table), on pymoo's ``GA``.

    Input: population size n, number of generations g
    P ← randomInitialization(n);  P ← evaluation(P)
    for i ∈ [1, g]:
        M ← selection(P)          binary tournament, Deb's rules
        Q ← variation(M)          BLX-α crossover (α = 0.5, prob 1.0), polynomial mutation (0.2)
        Q ← evaluation(Q)
        P ← survival(P, Q)        elitist μ+λ, Deb's order
    return P(1)

pymoo counts the initial population as generation 1, so g generations of Algorithm 1 are
``n_gen = g + 1`` pymoo generations and ``n·(g + 1)`` evaluations (15,300 for the paper's
300 × 50).  :class:`PaperGA` sets that termination itself.

A generation is done on arrays (:class:`~uhex.optimisers.population.ArrayPopulation`, one
batch evaluation by :class:`~uhex.optimisers.population.BatchEvaluator`): the same operators
draw the same numbers from the seed's generator as on pymoo's populations of individuals, so a
seed gives the same run, bit for bit, at a fraction of the bookkeeping.  With duplicate
elimination on, pymoo's own mating loop (and its populations) is used.  Under a certified
formulation the lean generation certifies only the offspring that survival reads
(:mod:`.deferred`): the same run.
"""
from __future__ import annotations

import math

from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.core.duplicate import NoDuplicateElimination
from pymoo.operators.sampling.rnd import FloatRandomSampling
from pymoo.termination.max_gen import MaximumGenerationTermination

from . import deb
from .deferred import settle
from .operators import (BLX_ALPHA, CROSSOVER_PROB, MUTATION_ETA, MUTATION_PROB, TOURNAMENT_PRESSURE, BLXAlpha,
                        DebSurvival, DebTournamentSelection, crossover_arrays, polynomial_mutation)
from .paper import N_GEN, POP_SIZE
from .population import ArrayPopulation, BatchEvaluator


class PaperGA(GA):
    """pymoo's GA configured as the paper's table; every setting a parameter, paper values by default.

    ``n_gen`` is Algorithm 1's g (generations after the initial population).  ``mutation_prob``
    is the probability that an offspring is mutated (pymoo ``prob``, per individual);
    ``mutation_prob_var`` the per-gene probability inside a mutated individual (None: 1/n_var);
    ``mutation_at_least_once`` makes a performed mutation change at least one gene.
    Duplicates are kept (``eliminate_duplicates=False``), as a plain GA does.
    ``lean=False`` runs on pymoo's populations of individuals (the reference the lean
    generations are checked against, and the benchmark's "before").
    """

    def __init__(self, pop_size: int = POP_SIZE, n_gen: int = N_GEN, *,
                 tournament_pressure: int = TOURNAMENT_PRESSURE,
                 alpha: float = BLX_ALPHA, crossover_prob: float = CROSSOVER_PROB,
                 mutation_prob: float = MUTATION_PROB, eta: float = MUTATION_ETA,
                 mutation_prob_var: float | None = None, mutation_at_least_once: bool = True,
                 eliminate_duplicates: bool = False, lean: bool = True, **kwargs):
        super().__init__(
            pop_size=pop_size,
            sampling=FloatRandomSampling(),
            selection=DebTournamentSelection(pressure=tournament_pressure),
            crossover=BLXAlpha(alpha=alpha, prob=crossover_prob),
            mutation=polynomial_mutation(prob=mutation_prob, eta=eta, prob_var=mutation_prob_var,
                                         at_least_once=mutation_at_least_once),
            survival=DebSurvival(),
            eliminate_duplicates=eliminate_duplicates,
            n_offsprings=pop_size,
            evaluator=kwargs.pop("evaluator", None) or BatchEvaluator(defer=lean),
            **kwargs,
        )
        self.generations = int(n_gen)
        # the lean generation needs no duplicate elimination (pymoo's mating loop refills what it removes)
        self.lean = bool(lean) and isinstance(self.eliminate_duplicates, NoDuplicateElimination)
        self.termination = MaximumGenerationTermination(self.generations + 1)
        self.params = {"pop_size": int(pop_size), "n_gen": int(n_gen), "tournament_pressure": int(tournament_pressure),
                       "alpha": float(alpha), "crossover_prob": float(crossover_prob),
                       "mutation_prob": float(mutation_prob), "eta": float(eta),
                       "mutation_prob_var": mutation_prob_var, "mutation_at_least_once": bool(mutation_at_least_once),
                       "eliminate_duplicates": bool(eliminate_duplicates), "survival": "mu+lambda (Deb)"}

    # --- Algorithm 1 ----------------------------------------------------------------------------
    # pymoo's evaluator performs P ← evaluation(P), and every Q ← evaluation(Q) below.

    def _initialize_infill(self):
        if not self.lean:
            return super()._initialize_infill()
        # P ← randomInitialization(n): uniform in the bounds (pymoo's FloatRandomSampling)
        sampling = self.initialization.sampling
        return ArrayPopulation(sampling._do(self.problem, self.pop_size, random_state=self.random_state))

    def _initialize_advance(self, infills=None, **kwargs):
        if self.lean:   # survival orders the whole initial population
            settle(self.problem, infills, len(infills))
        super()._initialize_advance(infills=infills, **kwargs)

    def _infill(self):
        if not self.lean:
            return super()._infill()  # pymoo's mating loop
        problem, P, rng = self.problem, self.pop, self.random_state
        selection, crossover, mutation = self.mating.selection, self.mating.crossover, self.mating.mutation
        n_matings = math.ceil(self.n_offsprings / crossover.n_offsprings)
        # M ← selection(P): n_matings pairs of parents, each parent a tournament winner
        M = selection.do(problem, P, n_matings, n_parents=crossover.n_parents, to_pop=False, random_state=rng,
                         algorithm=self)
        # Q ← variation(M): BLX-α crossover of each pair, then polynomial mutation of the children
        Q = crossover_arrays(crossover, problem, P.get("X")[M].swapaxes(0, 1), rng, algorithm=self)
        Q = mutation.mutate(problem, Q, rng)
        return ArrayPopulation(Q[: self.n_offsprings])

    def _advance(self, infills=None, **kwargs):
        # P ← survival(P, Q): μ+λ, the best μ of parents ∪ offspring by Deb's order
        # (certifying the offspring that can be among them; the others are discarded unjudged)
        settle(self.problem, infills, self.pop_size, known=self.pop)
        self.pop = self.survival.do(self.problem, type(self.pop).merge(self.pop, infills), n_survive=self.pop_size,
                                    algorithm=self, random_state=self.random_state, **kwargs)

    def _set_optimum(self):
        if not self.lean:
            return super()._set_optimum()
        # pymoo's filter_optimum for one objective: the best by Deb's rules (first of equals)
        self.opt = self.pop[[deb.best_index(*deb.f_and_cv(self.pop))]]
