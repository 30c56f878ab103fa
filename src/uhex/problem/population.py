"""Designs judged on a finger population under a formulation (``docs/fingers.md``).

:func:`judge_population` is what :meth:`Formulation.evaluate <uhex.problem.formulation.Formulation.evaluate>`
does when the formulation carries a population: every design on every finger, then the
population's robust verdict (:meth:`uhex.model.fingers.Population.combine`: feasible for
every finger; the fingers' |τ| aggregated).  The sampled check runs all (design, finger)
pairs in one call (:func:`uhex.backend.evaluate_fingers`); so does the certified check
(:func:`uhex.certify.certify` with ``fingers``: the pairs are its rows, each with its own Lp in
the enclosures); fingers whose Lp is the same share one certificate, since Lm enters only
through a clearance constraint.

A design that fails a sampled pose on any finger is infeasible for the population whatever its
other fingers' certificates say, so under a certified formulation its verdict is the sampled
one (as a single finger's is, :func:`uhex.certify.certify`): infeasible, with the sum of its
fingers' sampled violations.  Only the optimisers ask for no more (``per_finger=False``): their
designs are then certified only where every finger passes the sampled check.  Everything that
shows a design finger by finger (``evaluate``, ``draw``, the workbench, the study's report)
certifies every pair; the verdict is the same either way.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..backend import evaluate_fingers, resolve_backend
from ..model.constants import ModelConstants
from ..model.fingers import Population


@dataclass
class FingerVerdicts:
    """Per-finger results, arrays (N, F); ``certificates`` (one :class:`~uhex.certify.CertifiedResult`
    per finger) under a certified formulation, else None."""

    population: Population
    feasible: np.ndarray
    violation: np.ndarray
    magnitude: np.ndarray
    tau_mcp: np.ndarray
    tau_pip: np.ndarray
    failing: np.ndarray            # the failing constraint's name, "" where feasible
    certificates: list | None = None

    def fingers(self, i: int) -> list[dict]:
        """Design ``i`` on each finger, as plain numbers (``evaluate --json``'s ``fingers``)."""
        def num(x):
            return float(x) if np.isfinite(x) else None

        return [{"name": f.name, "Lp": f.Lp, "Lm": f.Lm, "weight": f.weight, "feasible": bool(self.feasible[i, j]),
                 "magnitude": num(self.magnitude[i, j]), "tau_mcp": num(self.tau_mcp[i, j]),
                 "tau_pip": num(self.tau_pip[i, j]), "failing": str(self.failing[i, j]) or None,
                 "violation": float(self.violation[i, j])}
                for j, f in enumerate(self.population.fingers)]

    def row(self, i: int) -> dict:
        """Where design ``i`` fails: the first failing finger's constraint (and pose, when certified)."""
        bad = np.flatnonzero(~self.feasible[i])
        if not len(bad):
            return {"failing": None, "pose_deg": None}
        j = int(bad[0])
        pose = self.certificates[j].row(i)["pose_deg"] if self.certificates is not None else None
        return {"failing": f"finger {self.population.fingers[j].name}: {self.failing[i, j]}", "pose_deg": pose,
                "finger": self.population.fingers[j].name}


def judge_population(formulation, designs, model: ModelConstants, population: Population,
                     backend: str | None = None, per_finger: bool = True, defer: bool = False,
                     exact_failures: bool = True):
    """The :class:`~uhex.problem.formulation.Verdict` of designs (N, 9) on ``population`` under
    ``formulation`` (its model ``model`` already applied); ``detail`` is a :class:`FingerVerdicts`.

    ``per_finger=False`` (the optimisers) certifies only the designs that pass the sampled check
    on every finger: the verdict is the same, and there is no per-finger ``detail`` (None) under
    a certified formulation, since the other designs' fingers are left uncertified.
    ``defer=True`` certifies nothing yet: the designs that would be certified are left pending
    (:meth:`~uhex.problem.formulation.Verdict.deferred`), with the magnitude certifying gives them.
    ``exact_failures=False`` (with ``per_finger=False``): a design that some finger's cells do not
    certify stays pending, known infeasible, its violation unknown when it would take that
    finger's sampled μ check to know it (:meth:`~uhex.problem.formulation.Formulation.evaluate`).
    """
    from .formulation import Verdict

    designs = np.atleast_2d(np.asarray(designs, dtype=float))
    ev = evaluate_fingers(designs, population.Lp, population.Lm, model, **({} if backend is None else
                                                                          {"backend": backend}))
    if not formulation.certified:
        feasible, violation, magnitude = ev.feasible, ev.violation, ev.magnitude
        detail = FingerVerdicts(population, feasible, violation, magnitude, ev.tau_mcp, ev.tau_pip, ev.failing())
        return Verdict(formulation.name, *population.combine(feasible, violation, magnitude), detail)
    from ..certify import certify

    # Lm places only the fingertip, which the check sees only through a clearance constraint:
    # fingers that share the lengths it sees share one certificate.  The distinct ones are
    # certified together, every (design, finger) pair in the same vectorised passes.
    seen = [(f.Lp, f.Lm) if model.clearance.as_constraint else f.Lp for f in population.fingers]
    first = [seen.index(k) for k in dict.fromkeys(seen)]
    distinct = [population.fingers[j] for j in first]
    everywhere = ev.feasible.all(axis=1)     # sampled-feasible on every finger
    rows = np.arange(len(designs)) if per_finger else np.flatnonzero(everywhere)
    # The sampled check just made is certify's own when it ran on the backend certify follows.
    same = resolve_backend("auto" if backend is None else backend) == resolve_backend()
    if defer and same:   # (on another backend the certificates' magnitudes come from certify's own sampled check)
        _, violation, magnitude = population.combine(ev.feasible, ev.violation, ev.magnitude)
        return Verdict.deferred(formulation.name, everywhere, violation, magnitude)
    options = formulation.options()
    exact_failures = exact_failures or per_finger or options.mu_min_deg <= 0
    res = certify(designs[rows], model, options,
                  fingers=([f.Lp for f in distinct], [f.Lm for f in distinct]),
                  sampled=ev.take(rows).fingers(first) if same else None, exact_failures=exact_failures)
    by_key = {k: res.finger(j, len(distinct)) for j, k in enumerate(dict.fromkeys(seen))}
    certificates = [by_key[k] for k in seen]

    def of_fingers(field):   # (len(rows), F): each finger's certificate field
        return np.stack([getattr(c, field) for c in certificates], axis=1)

    # The population's verdict: a design failing a sampled pose of some finger keeps its
    # sampled verdict (module docstring); the others their fingers' certificates.
    feasible = np.zeros(ev.feasible.shape, bool)
    feasible[rows] = of_fingers("certified")
    violation = ev.violation.astype(float)
    violation[rows] = np.where(everywhere[rows, None], of_fingers("violation"), violation[rows])
    magnitude = ev.magnitude.copy()
    magnitude[rows] = of_fingers("magnitude")
    verdict = population.combine(feasible, violation, magnitude)
    detail = None
    if per_finger:
        detail = FingerVerdicts(population, feasible, of_fingers("violation"), magnitude, ev.tau_mcp, ev.tau_pip,
                                of_fingers("failing"), certificates)
    if exact_failures:
        return Verdict(formulation.name, *verdict, detail)
    failed = np.zeros(len(designs), bool)     # some finger's sampled μ was not checked
    failed[rows] = everywhere[rows] & ~verdict[0][rows]
    return Verdict(formulation.name, verdict[0], np.where(failed, np.nan, verdict[1]), verdict[2], detail, failed)


class PopulationFigures:
    """The population's sampled verdict (feasible, magnitude, violation) of designs on ``model``: brute
    force's grid search under a formulation with a population (``run_bruteforce(evaluate=…)``; picklable
    for workers, and named by the population's hash in a checkpoint's identity)."""

    def __init__(self, formulation, backend: str | None = None):
        from dataclasses import replace

        self.formulation = replace(formulation, check="sampled")
        self.backend = backend
        where = f",{backend}" if backend else ""
        self.__qualname__ = f"PopulationFigures[{formulation.population.digest()[:16]}{where}]"

    def __call__(self, designs, model: ModelConstants):
        return self.formulation.evaluate(designs, model, backend=self.backend)
