"""The U-HEx link-length problem as a pymoo :class:`~pymoo.core.problem.Problem`.

One objective and one aggregated inequality constraint, vectorised over the population:

* ``F = −magnitude`` — pymoo minimises, the paper maximises |τ| at the closed pose.
  A design whose closed pose does not close has no magnitude (NaN); its F is the finite
  stand-in :data:`NAN_OBJECTIVE` (0, i.e. "no torque").  Such a design is always infeasible,
  so under Deb's rules it is ranked by its violation and the stand-in never decides anything.
* ``G = violation`` — the graded constraint violation of the chosen formulation
  (:mod:`.formulation`: ``paper``, the sampled check, or ``certified``; ≥ 0, and 0 exactly
  when the design is feasible under it), so pymoo's ``CV = max(0, G) = violation`` and
  ``FEAS ⇔ G ≤ 0``.

Any pymoo algorithm (GA, DE, CMA-ES, PSO, NSGA-II, …) runs on it unchanged.

Under a certified formulation an evaluator may ask for ``defer=True``
(:class:`~uhex.optimisers.population.BatchEvaluator`, for the paper's GA and BB-BC): the
designs that pass the sampled check are then left *pending* (output ``pending``, G = +∞) with
their F already exact, and :meth:`UHexProblem.judge` certifies them when the algorithm reads
their verdict (:mod:`uhex.optimisers.deferred`).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
from pymoo.config import Config
from pymoo.core.problem import Problem

from ..model.constants import ModelConstants
from ..model.evaluation import evaluate_numpy
from .formulation import Formulation, load_formulation
from .spaces import DesignSpace, get_space

# pymoo prints a hint on stdout when its compiled modules are missing; stdout must stay parseable.
Config.warnings["not_compiled"] = False

#: Objective value given to designs without a magnitude (they are infeasible anyway).
NAN_OBJECTIVE = 0.0


class UHexProblem(Problem):
    """Maximise |τ| at the closed pose over ``space``, subject to ``formulation``'s constraints.

    ``formulation``: a :class:`~.formulation.Formulation`, its name or file (default
    ``paper``); ``self.model`` is the model with the formulation applied.  ``backend`` is
    handed to :func:`uhex.evaluate` as ``backend=`` when given (None: the evaluator's
    default; the certified check follows ``UHEX_BACKEND``).  ``population`` (a
    :class:`~uhex.model.fingers.Population`, a file or ``"default"``; or carried by the
    formulation) makes the problem robust: feasible on every finger, F = −(the population's
    aggregate |τ|) (``docs/fingers.md``).  Each call to ``_evaluate``
    judges the whole population in one call.  The extra output ``magnitude`` (NaN where
    undefined) is stored on the individuals too.
    """

    def __init__(self, space: DesignSpace | str, model: ModelConstants | None = None, backend: str | None = None,
                 formulation: Formulation | str | None = None, population=None, **kwargs):
        self.space = get_space(space)
        if model is None:
            from ..model import load_model
            model = load_model()
        self.formulation = load_formulation(formulation)
        if population is not None:
            from ..model.fingers import load_population
            self.formulation = self.formulation.with_population(load_population(population))
        self.model = self.formulation.apply(model)
        self.backend = backend
        self.n_designs_evaluated = 0
        super().__init__(n_var=self.space.n_var, n_obj=1, n_ieq_constr=1,
                         xl=np.asarray(self.space.lower, dtype=float), xu=np.asarray(self.space.upper, dtype=float),
                         vtype=float, requires_kwargs=True, **kwargs)

    def evaluation(self, X, defer: bool = False, exact_failures: bool = True):
        """The formulation's :class:`~.formulation.Verdict` on searched values X (N, n_var), without
        the per-finger detail of a population (the search reads only the verdict); ``defer`` and
        ``exact_failures``: see the module docstring and :meth:`.formulation.Formulation.evaluate`."""
        return self.formulation.evaluate(self.space.full(X), self.model, backend=self.backend, per_finger=False,
                                         defer=defer, exact_failures=exact_failures)

    def reference(self, designs):
        """(feasible, magnitude) of full designs on the sampled numpy reference path (a run's
        reported figures, the same on every backend): the population's when it has one."""
        if self.formulation.population is None:
            ev = evaluate_numpy(designs, self.model)
            return ev.feasible, ev.magnitude
        v = replace(self.formulation, check="sampled").evaluate(designs, self.model, backend="numpy")
        return v.feasible, v.magnitude

    def _evaluate(self, X, out, *args, defer: bool = False, **kwargs):
        X = np.atleast_2d(np.asarray(X, dtype=float))
        verdict = self.evaluation(X, defer)
        self.n_designs_evaluated += len(X)
        out.update(self._outputs(verdict))

    def judge(self, X, exact_failures: bool = True) -> dict[str, np.ndarray]:
        """The outputs (F, G, magnitude) of searched values X (N, n_var), every design judged:
        what evaluating them without ``defer`` gives (the certification of pending designs).
        ``exact_failures=False``: the designs that fail certification may stay pending (their
        G +∞), when knowing their violation would take more work."""
        return self._outputs(self.evaluation(np.atleast_2d(np.asarray(X, dtype=float)), exact_failures=exact_failures))

    @staticmethod
    def _outputs(verdict) -> dict[str, np.ndarray]:
        magnitude = np.asarray(verdict.magnitude, dtype=float)
        violation = np.asarray(verdict.violation, dtype=float)
        violation = np.where(np.isnan(violation), np.inf, violation)  # never NaN in Deb's comparisons
        f = np.where(np.isfinite(magnitude), -magnitude, NAN_OBJECTIVE)
        out = {"F": f[:, None], "G": violation[:, None], "magnitude": magnitude}
        if verdict.pending is not None:
            out["pending"] = verdict.pending
        return out


def objective_to_magnitude(F) -> np.ndarray:
    """|τ| from pymoo objective values (the inverse of ``F = −magnitude``)."""
    return -np.asarray(F, dtype=float)
