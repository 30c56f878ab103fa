"""Multi-objective U-HEx design as a pymoo :class:`~pymoo.core.problem.Problem` (issue 11).

``F[:, k] = sign_k · value_k`` for the chosen objectives (pymoo minimises; a maximised
objective enters negated), ``G = violation`` (one aggregated constraint, ≥ 0, 0 exactly
when feasible), so pymoo's constrained domination is Deb's rules: feasible beats infeasible,
of two infeasible the smaller violation wins, of two feasible Pareto dominance decides.

The constraint violation comes from ONE pluggable place, the ``violation`` argument:
a callable ``violation(designs (N, 9)) -> (violation (N,), feasible (N,))``.  The default,
:func:`sampled_violation`, is the paper's formulation: the model's checks at the sampled
poses of the sweep, as :func:`uhex.evaluate` gives them.  Another formulation (e.g. the
certified one, constraints proven over the continuous motion) is plugged in by passing
its callable.  The optional stroke limit (``ObjectiveSettings.stroke_limit``) adds
max(0, stroke − stroke_max_mm) on top of whichever violation is used.

An objective that is undefined (NaN: the design is infeasible) enters F as the finite
stand-in 0; pymoo's survival ranks infeasible designs by their violation alone, so the
stand-in never decides anything.  For the same reason an optimiser's evaluation computes
the objectives that need the joints over the sweep (``size``, the costly one) only for the
designs its verdict keeps, feasible or pending: F is the stand-in at the others.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from pymoo.config import Config
from pymoo.core.problem import Problem

from ..model.constants import ModelConstants
from .objectives import ObjectiveSettings, load_settings, objective_values, parse_objectives
from .spaces import DesignSpace, get_space

Config.warnings["not_compiled"] = False

#: ``violation(designs) -> (violation, feasible)``
Violation = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
#: F of an undefined objective (its design is infeasible)
NAN_OBJECTIVE = 0.0


def sampled_violation(model: ModelConstants, backend: str | None = None) -> Violation:
    """The paper's formulation: the model's graded violation at the sweep's sampled poses."""
    from ..backend import evaluate

    def violation(designs):
        ev = evaluate(designs, model) if backend is None else evaluate(designs, model, backend=backend)
        return np.asarray(ev.violation, dtype=float), np.asarray(ev.feasible, dtype=bool)
    violation.formulation = "paper (sampled poses)"
    return violation


def formulation_violation(formulation, model: ModelConstants) -> Violation:
    """``formulation``'s verdict (:mod:`uhex.problem.formulation`; on its finger population, if it
    carries one) as the pluggable constraint.  Under a certified formulation it can also defer:
    ``violation.deferred(designs) -> (violation, feasible, pending)`` certifies nothing yet and
    leaves the sampled-feasible designs pending (:mod:`uhex.optimisers.deferred`)."""
    def violation(designs):
        verdict = formulation.evaluate(designs, model, per_finger=False)
        return verdict.violation, verdict.feasible
    violation.formulation = formulation.label()
    if formulation.certified:
        def deferred(designs):
            verdict = formulation.evaluate(designs, model, per_finger=False, defer=True)
            pending = np.zeros(len(verdict.feasible), bool) if verdict.pending is None else verdict.pending
            return verdict.violation, verdict.feasible, pending
        violation.deferred = deferred
    return violation


class MultiObjectiveProblem(Problem):
    """Optimise ``objectives`` of U-HEx designs over ``space``, subject to ``violation``.

    ``violation=None`` uses the sampled check of the evaluation the objectives already
    made (the same numbers as :func:`sampled_violation`, without evaluating twice).
    ``population`` (a :class:`~uhex.model.fingers.Population`): ``magnitude`` is the population's
    robust |τ| (the fingers' aggregate, the worst finger's by default; docs/fingers.md), and
    without a ``violation`` feasibility is every finger's sampled check.
    ``defer=True`` with a ``violation`` that can defer (:func:`formulation_violation` of a
    certified formulation): the designs that pass the sampled check are left *pending* (the
    output ``pending``, G = +∞; their objectives are exact already), for a survival that
    certifies what it reads (:class:`uhex.optimisers.deferred.SettledRankAndCrowding`) through
    :meth:`judge`.
    """

    def __init__(self, space: DesignSpace | str, objectives="magnitude,stroke,size",
                 model: ModelConstants | None = None, settings: ObjectiveSettings | None = None,
                 violation: Violation | None = None, backend: str | None = None, population=None,
                 defer: bool = False, **kwargs):
        from ..model import load_model

        self.space = get_space(space)
        if isinstance(objectives, str) or any(isinstance(o, str) for o in objectives):
            objectives = parse_objectives(objectives)
        self.objectives = tuple(objectives)
        self.model = load_model() if model is None else model
        self.settings = load_settings() if settings is None else settings
        self.violation = violation
        self.backend = backend
        self.population = population
        self.defer = bool(defer) and self.can_defer
        self.signs = np.array([o.sign for o in self.objectives])
        super().__init__(n_var=self.space.n_var, n_obj=len(self.objectives), n_ieq_constr=1,
                         xl=np.asarray(self.space.lower, dtype=float), xu=np.asarray(self.space.upper, dtype=float),
                         vtype=float, **kwargs)

    @property
    def can_defer(self) -> bool:
        """Whether the constraint can leave certification for later (``defer``)."""
        return hasattr(self.violation, "deferred")

    @property
    def formulation(self) -> str:
        """Which constraint formulation decides feasibility."""
        if self.violation is None:
            return "paper (sampled poses)"
        return getattr(self.violation, "formulation", getattr(self.violation, "__name__", "custom"))

    def assess(self, designs) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
        """(objective values by name, violation, feasible) of complete designs (N, 9)."""
        values, cv, feasible, _ = self._assess(designs, defer=False)
        return values, cv, feasible

    def _assess(self, designs, defer: bool, kept_only: bool = False):
        """:meth:`assess`, and the designs left pending (``defer``: see the class docstring).

        ``kept_only`` (an optimiser's evaluation): the objectives that need the joints (``size``)
        are computed only for the designs the verdict keeps, feasible or pending, and are NaN
        (F: the stand-in) at the others, whose objectives no survival or selection reads."""
        ev = model_finger = self._sampled(designs)
        if self.population is not None:
            ev, magnitude = self._on_population(designs, ev)
        pending = np.zeros(len(designs), bool)
        if self.violation is None:
            cv, feasible = np.asarray(ev.violation, dtype=float), np.asarray(ev.feasible, dtype=bool)
        elif defer:
            cv, feasible, pending = self.violation.deferred(designs)
        else:
            cv, feasible = self.violation(designs)
        cv, feasible = self._with_stroke_limit(np.asarray(cv, dtype=float), np.asarray(feasible, dtype=bool), ev)
        pending = np.asarray(pending, dtype=bool)
        values, _ = objective_values(designs, self.objectives, self.model, self.settings, evaluation=model_finger,
                                     rows=feasible | pending if kept_only else None, **self._on_backend)
        if self.population is not None and "magnitude" in values:
            values = {**values, "magnitude": magnitude}
        return values, np.where(np.isnan(cv), np.inf, cv), feasible, pending

    def _with_stroke_limit(self, cv, feasible, ev):
        """The optional stroke limit on top of the formulation's verdict."""
        if not self.settings.stroke_limit:
            return cv, feasible
        stroke = np.nan_to_num(np.asarray(ev.stroke, dtype=float), nan=np.inf)
        excess = np.maximum(stroke - self.settings.stroke_max_mm, 0.0)
        excess = np.where(np.isfinite(excess), excess, 1e6)
        return cv + excess, feasible & (excess == 0.0)

    def judge(self, X) -> np.ndarray:
        """G (N, 1) of searched values X, every design judged: the certification of pending
        designs (their objectives do not depend on it)."""
        designs = self.space.full(np.atleast_2d(np.asarray(X, dtype=float)))
        cv, feasible = (np.asarray(a) for a in self.violation(designs))
        ev = self._sampled(designs) if self.settings.stroke_limit else None
        cv, feasible = self._with_stroke_limit(cv.astype(float), feasible.astype(bool), ev)
        return self._constraint(np.where(np.isnan(cv), np.inf, cv), feasible)

    @property
    def _on_backend(self) -> dict:
        """The keyword that runs an evaluation on this problem's backend (none: the default's)."""
        return {} if self.backend is None else {"backend": self.backend}

    def _sampled(self, designs):
        """The sampled evaluation of designs (N, 9) on the model's finger."""
        from ..backend import evaluate

        return evaluate(designs, self.model, **self._on_backend)

    @staticmethod
    def _constraint(cv, feasible) -> np.ndarray:
        """G ≤ 0 ⇔ feasible: a formulation may call a design infeasible at zero graded violation."""
        return np.where(feasible, 0.0, np.maximum(cv, np.finfo(float).tiny))[:, None]

    def _on_population(self, designs, ev):
        """The evaluation with the population's sampled verdict in place of the model finger's,
        and the population's magnitude (the aggregate over fingers)."""
        from dataclasses import replace

        from ..backend import evaluate_fingers

        pop = self.population
        every = evaluate_fingers(designs, pop.Lp, pop.Lm, self.model, **self._on_backend)
        feasible, violation, magnitude = pop.combine(every.feasible, every.violation, every.magnitude)
        return (replace(ev, feasible=np.asarray(feasible, bool), violation=np.asarray(violation, float)),
                np.asarray(magnitude, dtype=float))

    def F_of(self, values: dict[str, np.ndarray]) -> np.ndarray:
        """pymoo's F (N, n_obj) from objective values."""
        V = np.stack([values[o.name] for o in self.objectives], axis=1)
        return np.where(np.isfinite(V), V * self.signs, NAN_OBJECTIVE)

    def values_of(self, F) -> np.ndarray:
        """Objective values (each in its own direction) from pymoo's F."""
        return np.asarray(F, dtype=float) * self.signs

    def _evaluate(self, X, out, *args, **kwargs):
        designs = self.space.full(np.atleast_2d(np.asarray(X, dtype=float)))
        values, cv, feasible, pending = self._assess(designs, defer=self.defer, kept_only=True)
        out["F"] = self.F_of(values)
        out["G"] = self._constraint(cv, feasible)
        if self.defer:
            out["pending"] = pending
