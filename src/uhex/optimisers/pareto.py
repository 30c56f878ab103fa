"""Multi-objective runs on U-HEx → a :class:`ParetoResult` (issue 11; docs/pareto.md).

The multi-objective algorithms have their own small registry, :data:`MO_ALGORITHMS`:
the single-objective registry (:mod:`uhex.optimisers.registry`) is read by the runner,
whose record (best magnitude, convergence history) and budget rules are single-objective,
and it already has an ``nsga2`` entry (NSGA-II on |τ| alone, a baseline of the study).
Here a population n and g generations mean n·g evaluations for every algorithm (pymoo's
``n_gen`` counts the initial population as generation 1; MO-BBBC's iterations likewise).

The front reported is the non-dominated set of the final population's feasible members,
duplicates removed, re-evaluated on the numpy reference path (so that a seed gives the
same front on every backend) and filtered again after that re-evaluation.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from pymoo.core.callback import Callback
from pymoo.indicators.hv import HV
from pymoo.optimize import minimize
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from ..errors import UhexError
from ..model.design import design_dict
from ..problem.multi import MultiObjectiveProblem
from ..validate import whole_number
from .deferred import SettledRankAndCrowding

#: pymoo's defaults for a population and generations when none are given
POP_SIZE, N_GEN = 100, 100
#: the hypervolume's reference point in normalised objective space (every coordinate)
HV_REFERENCE = 1.1


def _nsga2(pop_size, n_gen, n_obj):
    from pymoo.algorithms.moo.nsga2 import NSGA2
    # pymoo's own survival, certifying first what it ranks: the same run (.deferred)
    return NSGA2(pop_size=pop_size, survival=SettledRankAndCrowding()), {"pop_size": pop_size, "n_gen": n_gen}


def reference_directions(n_obj: int, pop_size: int) -> np.ndarray:
    """Das–Dennis directions (pymoo's ``get_reference_directions``), the most that fit in ``pop_size``."""
    from pymoo.util.ref_dirs import get_reference_directions
    from scipy.special import comb

    def count(partitions):
        return comb(partitions + n_obj - 1, n_obj - 1, exact=True)

    partitions = 1
    while count(partitions + 1) <= pop_size:
        partitions += 1
    return get_reference_directions("das-dennis", n_obj, n_partitions=partitions)


def seeded_cv_tournament(pop, P, random_state=None, **kwargs):
    """pymoo's NSGA-III tournament (``comp_by_cv_then_random``) with every tie broken by the run's random state.

    pymoo 0.6.2's own version breaks a tie between two equally infeasible members without the
    run's random state, so the same seed could give different fronts.
    """
    from pymoo.operators.selection.tournament import compare

    S = np.empty(P.shape[0], dtype=int)
    for i, (a, b) in enumerate(P[:, :2]):
        if pop[a].CV > 0.0 or pop[b].CV > 0.0:
            S[i] = compare(a, pop[a].CV, b, pop[b].CV, method="smaller_is_better", return_random_if_equal=True,
                           random_state=random_state)
        else:
            S[i] = random_state.choice([a, b])
    return S[:, None]


def _nsga3(pop_size, n_gen, n_obj):
    from pymoo.algorithms.moo.nsga3 import NSGA3
    from pymoo.operators.selection.tournament import TournamentSelection
    dirs = reference_directions(n_obj, pop_size)
    selection = TournamentSelection(func_comp=seeded_cv_tournament)
    return NSGA3(ref_dirs=dirs, pop_size=pop_size, selection=selection), {"pop_size": pop_size, "n_gen": n_gen,
                                                     "ref_dirs": f"das-dennis, {len(dirs)} directions"}


#: MO-BBBC on U-HEx moves every gene in the bang (its default, 3/n_var, was chosen on the
#: 30-variable ZDT problems): on experiment 1 at 300 × 50 (the earlier model) the front's magnitude end then
#: reaches 54.66 N·mm against the GA's 54.41, where 3/n_var = 0.5 stalls at 49.5 (docs/pareto.md).
UHEX_GENE_PROB = 1.0


def _mobbbc(pop_size, n_gen, n_obj):
    from .mobbbc import MOBBBC
    algorithm = MOBBBC(pop_size=pop_size, n_gen=n_gen, gene_prob=UHEX_GENE_PROB)
    return algorithm, dict(algorithm.params)


#: name → (what it is, factory(pop_size, n_gen, n_obj) -> (pymoo algorithm, effective parameters))
MO_ALGORITHMS = {
    "nsga2": ("pymoo's NSGA-II (Deb et al. 2002)", _nsga2),
    "nsga3": ("pymoo's NSGA-III (Deb & Jain 2014), Das–Dennis reference directions", _nsga3),
    "mobbbc": ("multi-objective Big Bang–Big Crunch (uhex.optimisers.mobbbc)", _mobbbc),
}


def mo_algorithm(name: str):
    found = MO_ALGORITHMS.get(str(name).strip().lower())
    if found is None:
        raise UhexError(f"unknown multi-objective algorithm {name!r} (expected {', '.join(MO_ALGORITHMS)})")
    return found


# --- the front and what is said about it ---------------------------------------------------------

def span(ideal, nadir) -> np.ndarray:
    """nadir − ideal per objective, 1 where that is zero (a front with one value there)."""
    return np.where(nadir - ideal > 0, nadir - ideal, 1.0)


def normalise(Fmin, ideal, nadir) -> np.ndarray:
    """(F − ideal)/span per objective."""
    return (np.asarray(Fmin, dtype=float) - ideal) / span(ideal, nadir)


def hypervolume(Fmin, ideal, nadir) -> float:
    """pymoo's HV of minimised objectives ``Fmin`` normalised by [ideal, nadir], reference 1.1 each."""
    Fmin = np.atleast_2d(np.asarray(Fmin, dtype=float))
    if len(Fmin) == 0:
        return 0.0
    return float(HV(ref_point=np.full(Fmin.shape[1], HV_REFERENCE))(normalise(Fmin, ideal, nadir)))


def knee_index(Fmin, ideal, nadir) -> int:
    """The member closest (Euclidean) to the ideal point in normalised objective space."""
    return int(np.argmin(np.linalg.norm(normalise(Fmin, ideal, nadir), axis=1)))


def non_dominated(Fmin) -> np.ndarray:
    """Indices of the non-dominated rows of ``Fmin`` (minimised)."""
    if len(Fmin) == 0:
        return np.zeros(0, dtype=int)
    return np.sort(NonDominatedSorting().do(np.asarray(Fmin, dtype=float), only_non_dominated_front=True))


class FrontHistory(Callback):
    """After each generation: (seconds since start, evaluations, minimised F of the feasible non-dominated members)."""

    def __init__(self):
        super().__init__()
        self.t0 = time.perf_counter()
        self.records: list[tuple[float, int, np.ndarray]] = []

    def notify(self, algorithm):
        opt = algorithm.opt
        F = np.zeros((0, algorithm.problem.n_obj))
        if opt is not None and len(opt):
            feasible = opt.get("CV")[:, 0] <= 0
            F = np.asarray(opt.get("F"), dtype=float)[feasible]
        self.records.append((time.perf_counter() - self.t0, int(algorithm.evaluator.n_eval), F))


@dataclass
class ParetoResult:
    algorithm: str
    space: str
    seed: int
    objectives: tuple            # the Objective records, in order
    formulation: str
    params: dict
    designs: np.ndarray          # (M, 9) mm, the front
    values: np.ndarray           # (M, k) objective values, each in its own direction
    evaluations: int
    wall_time_s: float
    settings: dict = field(default_factory=dict)
    history: list = field(default_factory=list)   # FrontHistory.records, when asked for

    @property
    def names(self) -> list[str]:
        return [o.name for o in self.objectives]

    @property
    def signs(self) -> np.ndarray:
        return np.array([o.sign for o in self.objectives])

    @property
    def Fmin(self) -> np.ndarray:
        return self.values * self.signs

    @property
    def ideal(self) -> np.ndarray:
        return self.Fmin.min(axis=0)

    @property
    def nadir(self) -> np.ndarray:
        return self.Fmin.max(axis=0)

    @property
    def hypervolume(self) -> float | None:
        return hypervolume(self.Fmin, self.ideal, self.nadir) if len(self.values) else None

    @property
    def reference_point(self) -> dict[str, float]:
        """The HV reference point in objective units (1.1 in normalised space)."""
        if not len(self.values):
            return {}
        ref = self.ideal + HV_REFERENCE * span(self.ideal, self.nadir)
        return dict(zip(self.names, (ref * self.signs).tolist()))

    @property
    def knee(self) -> int | None:
        return knee_index(self.Fmin, self.ideal, self.nadir) if len(self.values) else None

    def extreme(self, name: str) -> int:
        """The member best in objective ``name``."""
        return int(np.argmin(self.Fmin[:, self.names.index(name)]))

    def to_dict(self) -> dict:
        front = [{"design": design_dict(d), "objectives": dict(zip(self.names, v.tolist())), "feasible": True}
                 for d, v in zip(self.designs, self.values)]
        return {"front": front, "hypervolume": self.hypervolume, "reference_point": self.reference_point,
                "hypervolume_definition": "pymoo HV of the objectives (maximised ones negated) normalised to "
                                          f"[ideal, nadir] of the front, reference point {HV_REFERENCE} per objective",
                "knee": self.knee, "extremes": {n: self.extreme(n) for n in self.names} if len(front) else {},
                "objectives": {o.name: {"direction": o.direction, "unit": o.unit} for o in self.objectives},
                "formulation": self.formulation, "algorithm": self.algorithm, "space": self.space,
                "seed": self.seed, "params": self.params, "settings": self.settings,
                "evaluations": self.evaluations, "wall_time_s": self.wall_time_s,
                "history": [[t, n, F.tolist()] for t, n, F in self.history]}

    @classmethod
    def from_dict(cls, d: dict) -> "ParetoResult":
        """The result back from :meth:`to_dict` (a stored study unit)."""
        from ..model.design import design_vector
        from ..problem.objectives import parse_objectives

        objectives = parse_objectives(",".join(d["objectives"]))
        names = [o.name for o in objectives]
        designs = np.array([design_vector(m["design"]) for m in d["front"]]).reshape(-1, 9)
        values = np.array([[m["objectives"][n] for n in names] for m in d["front"]], dtype=float)
        history = [(float(t), int(n), np.array(F, dtype=float).reshape(-1, len(names))) for t, n, F in d["history"]]
        return cls(d["algorithm"], d["space"], int(d["seed"]), objectives, d["formulation"], d["params"], designs,
                   values.reshape(-1, len(names)), int(d["evaluations"]), float(d["wall_time_s"]),
                   d.get("settings", {}), history)


def front_of(problem: MultiObjectiveProblem, X) -> tuple[np.ndarray, np.ndarray]:
    """(designs, values) of the feasible non-dominated members of searched points X, re-evaluated."""
    X = np.unique(np.atleast_2d(np.asarray(X, dtype=float)), axis=0) if len(X) else np.zeros((0, problem.n_var))
    designs = problem.space.full(X) if len(X) else np.zeros((0, 9))
    if not len(designs):
        return designs, np.zeros((0, problem.n_obj))
    reference = MultiObjectiveProblem(problem.space, problem.objectives, problem.model, problem.settings,
                                      problem.violation, backend="numpy", population=problem.population)
    values, _, feasible = reference.assess(designs)
    V = np.stack([values[o.name] for o in problem.objectives], axis=1)
    keep = feasible & np.all(np.isfinite(V), axis=1)
    designs, V = designs[keep], V[keep]
    nd = non_dominated(V * problem.signs)
    return designs[nd], V[nd]


def run_pareto(algorithm: str, space, objectives="magnitude,stroke,size", model=None, seed: int = 0, *,
               pop_size: int = POP_SIZE, n_gen: int = N_GEN, settings=None, violation=None,
               backend: str | None = None, history: bool = False, population=None) -> ParetoResult:
    """One multi-objective run; ``violation`` is the pluggable constraint formulation (see
    :class:`~uhex.problem.multi.MultiObjectiveProblem`; default: the paper's sampled check);
    ``population``: a finger population (``magnitude`` then the worst finger's, by default).
    ``history``: record each generation's front (:class:`FrontHistory`)."""
    name = str(algorithm).strip().lower()
    _, factory = mo_algorithm(name)
    seed = whole_number(seed, "seed", 0)
    pop_size = whole_number(pop_size, "population size", 4)
    n_gen = whole_number(n_gen, "number of generations", 1)
    problem = MultiObjectiveProblem(space, objectives, model, settings, violation, backend, population)
    algo, effective = factory(pop_size, n_gen, problem.n_obj)
    # A survival that certifies what it ranks lets the problem leave certification to it (.deferred).
    problem.defer = problem.can_defer and isinstance(getattr(algo, "survival", None), SettledRankAndCrowding)
    recorder = FrontHistory() if history else None
    t0 = time.perf_counter()
    res = minimize(problem, algo, ("n_gen", n_gen), seed=seed, verbose=False, copy_algorithm=False,
                   **({"callback": recorder} if recorder else {}))
    wall = time.perf_counter() - t0
    X = res.opt.get("X") if res.opt is not None and len(res.opt) else np.zeros((0, problem.n_var))
    cv = res.opt.get("CV")[:, 0] if len(X) else np.zeros(0)
    designs, values = front_of(problem, X[cv <= 0] if len(X) else X)
    return ParetoResult(name, problem.space.name, seed, problem.objectives, problem.formulation,
                        {**effective, "seed": seed}, designs, values, int(algo.evaluator.n_eval), wall,
                        problem.settings.as_dict(), recorder.records if recorder else [])
