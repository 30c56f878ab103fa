"""One optimisation run on U-HEx → a :class:`~uhex.optimisers.result.RunResult`.

``run_optimizer(algorithm, space, model, seed, pop_size=300, n_gen=50, progress=None, **params)``
for any algorithm of :mod:`uhex.optimisers.registry` (``ga``, ``bbbc``, ``de``, ``cmaes``,
``pso``, ``nsga2``, ``bruteforce``); brute force is delegated to
:func:`uhex.optimisers.bruteforce.run_bruteforce`.  :func:`prepare_run` checks everything
first and returns the run unstarted, so that a caller can say what it is about to run.

What is recorded (a pymoo :class:`~pymoo.core.callback.Callback`, once per generation, i.e.
after every evaluated population): the best-so-far feasible magnitude (None before any
feasible design), the best-so-far violation (0 once a feasible design was seen), the
evaluations so far and the wall time since the start.  ``history[k]`` belongs to the k-th
evaluated population: for the GA, history[0] is the initial population and history[g] the
state after generation g (so ``generations == n_gen + 1``); for BB-BC history[k] is after
iteration k + 1 (``generations == n_gen``); for the baselines, after each of their own
generations.  ``magnitude``/``best_design`` are the best feasible design ever evaluated
(all nine lengths); with none feasible, ``best_design`` is the least infeasible one.

The constraint is the chosen formulation's violation (``formulation=``: ``paper``, the
default, or ``certified``, a file, a :class:`~uhex.problem.formulation.Formulation`;
:mod:`uhex.problem.formulation`); its name is recorded in ``params["formulation"]`` and its
constants in ``formulation``.  Brute force under a certified formulation certifies
the grid's best sampled-feasible designs in order (:mod:`.certified_top`).

The same seed gives bit-identical results (all fields but the timings).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
from pymoo.core.callback import Callback
from pymoo.optimize import minimize

from ..backend import resolve_backend
from ..model import design_dict, load_model
from ..model.constants import ModelConstants
from ..problem.formulation import Formulation, load_formulation
from ..problem.problem import UHexProblem
from ..problem.spaces import DesignSpace, get_space
from ..validate import whole_number
from . import deb
from . import certified_top
from .paper import N_GEN, POP_SIZE
from .registry import Algorithm, lookup
from .result import RunResult, SearchConditions

#: ``progress(done, total, best magnitude or None)``
Progress = Callable[[int, int, "float | None"], None]


class RunRecorder(Callback):
    """Best-so-far record of a pymoo run, one entry per generation (see the module docstring).

    Works on any single-objective pymoo problem: it tracks the best feasible objective F
    (Deb: smallest F among CV ≤ 0) and the smallest violation seen among the newly evaluated
    individuals (``algorithm.off``) of each generation.  A member whose certification the
    algorithm left pending (:mod:`.deferred`) has CV = +∞: it is never the record's, and could
    not have improved it.
    """

    def __init__(self, progress: Progress | None = None, total: int | None = None, unit: str = "generations",
                 to_value: Callable[[float], float] = lambda f: f,
                 on_best: Callable[[np.ndarray, float], None] | None = None):
        super().__init__()
        self.progress, self.total, self.unit, self.to_value = progress, total, unit, to_value
        self.on_best = on_best  # on_best(x, value) whenever the best feasible design improves
        self.t0 = time.perf_counter()
        self.best_f: float | None = None
        self.best_x: np.ndarray | None = None
        self.best_cv = math.inf
        self.least_infeasible_x: np.ndarray | None = None
        self.history: list[float | None] = []
        self.history_violation: list[float] = []
        self.history_evaluations: list[int] = []
        self.history_time_s: list[float] = []

    def start(self) -> None:
        self.t0 = time.perf_counter()

    def observe(self, pop) -> None:
        """Fold a population of evaluated individuals into the best-so-far record."""
        if pop is None or len(pop) == 0:
            return
        F, CV = deb.f_and_cv(pop)
        f = np.asarray(F, dtype=float).reshape(len(pop), -1)[:, 0]
        cv = np.asarray(CV, dtype=float).reshape(len(pop), -1)[:, 0]
        cv = np.where(np.isnan(cv), np.inf, np.maximum(cv, 0.0))
        ok = deb.is_feasible(cv) & np.isfinite(f)
        if ok.any():
            i = int(np.argmin(np.where(ok, f, np.inf)))
            if self.best_f is None or f[i] < self.best_f:
                self.best_f, self.best_x = float(f[i]), np.array(pop[i].X, dtype=float)
                if self.on_best is not None:
                    self.on_best(self.best_x, float(self.to_value(self.best_f)))
        j = int(np.argmin(cv))
        if cv[j] < self.best_cv or self.least_infeasible_x is None:
            if cv[j] < self.best_cv:
                self.best_cv = float(cv[j])
            self.least_infeasible_x = np.array(pop[j].X, dtype=float)

    def notify(self, algorithm) -> None:
        self.observe(algorithm.off if algorithm.off is not None else algorithm.pop)
        value = None if self.best_f is None else float(self.to_value(self.best_f))
        n_eval = int(algorithm.evaluator.n_eval)
        self.history.append(value)
        self.history_violation.append(0.0 if self.best_f is not None else float(self.best_cv))
        self.history_evaluations.append(n_eval)
        self.history_time_s.append(time.perf_counter() - self.t0)
        if self.progress is not None:
            done = n_eval if self.unit == "evaluations" else len(self.history)
            total = self.total if self.total is not None else done
            self.progress(min(done, total), total, value)

    @property
    def best_design_x(self) -> np.ndarray | None:
        return self.best_x if self.best_x is not None else self.least_infeasible_x


@dataclass(frozen=True)
class PreparedRun:
    """A checked run, not yet started (:func:`prepare_run`); :meth:`run` runs it."""

    algorithm: Algorithm
    space: DesignSpace
    model: ModelConstants
    seed: int
    pop_size: int
    n_gen: int
    params: dict
    backend: str | None = None
    formulation: Formulation = None  # filled by prepare_run (default: paper)

    def describe_budget(self) -> str:
        """What the population size and generations mean for this algorithm, with the numbers."""
        return self.algorithm.describe_budget(self.pop_size, self.n_gen)

    def run(self, progress: Progress | None = None,
            on_best: Callable[[np.ndarray, float], None] | None = None) -> RunResult:
        """Run it; ``progress`` as in :func:`run_optimizer`; ``on_best(design9, magnitude)`` each time the
        best feasible design improves (not called by brute force)."""
        if self.algorithm.factory is None:
            return self._run_bruteforce(progress)
        spec, space, pop_size, n_gen = self.algorithm, self.space, self.pop_size, self.n_gen
        algo, termination, effective = spec.factory(pop_size, n_gen, self.params, space.n_var)
        problem = UHexProblem(space, self.model, backend=self.backend, formulation=self.formulation)
        recorder = RunRecorder(progress, spec.budget.progress_total(pop_size, n_gen), spec.budget.progress_unit,
                               to_value=lambda f: -f,
                               on_best=None if on_best is None else lambda x, m: on_best(space.full(x)[0], m))
        recorder.start()
        minimize(problem, algo, termination, seed=self.seed, callback=recorder, verbose=False, copy_algorithm=False)
        wall = time.perf_counter() - recorder.t0

        x = recorder.best_design_x
        feasible = recorder.best_f is not None
        magnitude = float(-recorder.best_f) if feasible else None
        if feasible:
            # Report the best design's figures from the numpy reference path, so that the same
            # seed gives bit-identical results on every backend (the kernel agrees to ~1e-12).
            # Under a certified formulation the magnitude is the same sampled |τ| at the closed
            # pose, and a certified design is feasible on the sampled reference path too.
            ref_feasible, ref_magnitude = problem.reference(space.full(x))
            if ref_feasible[0]:
                magnitude = float(ref_magnitude[0])
        return RunResult(
            algorithm=spec.name, space=space.name, seed=self.seed,
            params={**effective, "seed": self.seed, "formulation": self.formulation.name},
            variables=list(space.variables),
            best_design=design_dict(space.full(x)[0]) if x is not None else {},
            magnitude=magnitude,
            feasible=feasible, violation=0.0 if feasible else float(recorder.best_cv),
            evaluations=int(algo.evaluator.n_eval), generations=len(recorder.history),
            history=list(recorder.history), history_violation=list(recorder.history_violation),
            history_time_s=list(recorder.history_time_s), history_evaluations=list(recorder.history_evaluations),
            wall_time_s=wall,
            search=SearchConditions(n_var=space.n_var, backend=resolve_backend(self.backend or "auto"),
                                    progress_unit=spec.budget.progress_unit,
                                    evaluation_budget=spec.budget.evaluations(pop_size, n_gen)),
            formulation=self.formulation.as_dict(),
        )

    def _run_bruteforce(self, progress: Progress | None) -> RunResult:
        """The grid search (its progress callback takes (done, total))."""
        kwargs = dict(self.params)
        if progress is not None:
            kwargs["progress"] = lambda done, total: progress(done, total, None)
        if self.backend is not None:
            kwargs["backend"] = self.backend
        result, certified = certified_top.run_grid(self.space, self.model, self.formulation, **kwargs)
        return certified_top.run_result(result, certified, self.formulation, seed=self.seed)


def prepare_run(algorithm: str, space: DesignSpace | str, model: ModelConstants | None = None, seed: int = 0, *,
                pop_size: int = POP_SIZE, n_gen: int = N_GEN, backend: str | None = None,
                formulation: Formulation | str | None = None, **params) -> PreparedRun:
    """Check a run's every input (bad input → UhexError) and return it unstarted."""
    formulation = load_formulation(formulation)
    spec = lookup(algorithm)
    space = get_space(space)
    model = load_model() if model is None else model
    seed = whole_number(seed, "seed", 0)
    pop_size = whole_number(pop_size, "population size", 2)
    n_gen = whole_number(n_gen, "number of generations", 1)
    return PreparedRun(spec, space, model, seed, pop_size, n_gen, spec.check_params(params), backend, formulation)


def run_optimizer(algorithm: str, space: DesignSpace | str, model: ModelConstants | None = None, seed: int = 0, *,
                  pop_size: int = POP_SIZE, n_gen: int = N_GEN, progress: Progress | None = None,
                  backend: str | None = None, formulation: Formulation | str | None = None, **params) -> RunResult:
    """Run ``algorithm`` on U-HEx over ``space``; see the module docstring for what is recorded.

    ``progress(done, total, best_magnitude)`` is called after every generation: ``done`` and
    ``total`` count generations (GA: including the initial population; BB-BC: iterations) or,
    for the budget-limited baselines, evaluations (the registry's budget rule says which).
    ``params`` are the algorithm's own parameters (its registry record lists them; for
    ``bruteforce`` e.g. ``step``; brute force ignores ``pop_size`` and ``n_gen``).
    ``backend`` is passed to the model's evaluator when given; ``formulation`` names the
    problem (default ``paper``; :mod:`uhex.problem.formulation`).
    """
    return prepare_run(algorithm, space, model, seed, pop_size=pop_size, n_gen=n_gen, backend=backend,
                       formulation=formulation, **params).run(progress)
