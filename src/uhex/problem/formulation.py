"""Formulations: the problem a design is judged under, read from data (``docs/formulations.md``).

A formulation says which check decides feasibility and which constants it changes in the
model:

* ``paper`` — the paper's problem: closure, slider windows and torque ratio at the poses of
  the model's sampled sweep (:func:`uhex.evaluate`), with the model's windows;
* ``certified`` — the same constraints and the transmission angles at *every* pose of the
  continuous motion (:func:`uhex.certify.certify`), with slider windows and μ_min derived
  from the published designs' continuous motion (stored as numbers, with their source).

They live in ``uhex/problem/data/formulations.toml``; a user's file of the same form is read
with ``FILE`` (its only table) or ``FILE:NAME``.  :func:`load_formulation` is the one place
every command gets a formulation from.  :meth:`Formulation.apply` gives the model with the
formulation's windows and sweep step; :meth:`Formulation.evaluate` judges designs.

The library's functions default to :data:`PAPER` (stored studies and calibrations keep the
paper's problem); the commands that ask for a design default to :data:`DEFAULT` (certified).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

import numpy as np

from ..backend import evaluate as sampled_evaluate
from ..errors import UhexError
from ..model.constants import ModelConstants
from ..model.fingers import Population
from ..validate import is_real, known_table, parse_toml, read_toml, real_number

PAPER = "paper"
CERTIFIED = "certified"
#: The formulation of ``uhex evaluate / optimize / bruteforce / draw`` when none is named.
DEFAULT = CERTIFIED
CHECKS = ("sampled", "certified")
DATA_FILE = "formulations.toml"
_KEYS = {"description", "check", "c1_limits", "c2_limits", "sweep_step_deg", "mu_min_deg", "mu_angles", "ratio_on",
         "source"}
_CERTIFIED_ONLY = ("mu_min_deg", "mu_angles", "ratio_on")


class FormulationError(UhexError):
    """A formulation that is unknown or whose file cannot be used."""


@dataclass(frozen=True)
class Formulation:
    """One formulation (a table of the formulations file); see the module docstring."""

    name: str
    check: str
    description: str = ""
    c1_limits: tuple[float, float] | None = None
    c2_limits: tuple[float, float] | None = None
    sweep_step_deg: float | None = None
    mu_min_deg: float = 0.0
    mu_angles: tuple[str, ...] = ("B", "J", "G")
    ratio_on: str = "torque"
    source: dict = field(default_factory=dict, compare=False, hash=False)
    #: The fingers designs are judged on (None: the model file's one finger); ``docs/fingers.md``.
    population: Population | None = None

    @property
    def certified(self) -> bool:
        return self.check == "certified"

    def options(self):
        """The :class:`uhex.certify.Options` of a certified formulation."""
        from ..certify import Options

        return Options(mu_min_deg=self.mu_min_deg, mu_angles=tuple(self.mu_angles), ratio_on=self.ratio_on)

    def with_sweep_step(self, step_deg: float | None) -> "Formulation":
        """This formulation with the sampled sweep's step replaced (None: unchanged)."""
        if step_deg is None:
            return self
        return replace(self, sweep_step_deg=real_number(step_deg, "sweep step (degrees)", 0.0, 90.0, open_lo=True))

    def with_population(self, population: Population | None) -> "Formulation":
        """This formulation judging designs on ``population`` (None: on the model's own finger)."""
        return replace(self, population=population)

    def apply(self, model: ModelConstants) -> ModelConstants:
        """``model`` with this formulation's windows and sweep step in place of its own."""
        changes = {k: v for k, v in (("c1_limits", self.c1_limits), ("c2_limits", self.c2_limits),
                                     ("sweep_step_deg", self.sweep_step_deg)) if v is not None}
        if not changes:
            return model
        keys = {"sweep_step_deg": "step_deg"}  # the model file's name of each constant
        sources = {**model.sources, **{keys.get(k, k): f"formulation {self.name}" for k in changes}}
        return model.replace(**changes, sources=sources)

    def evaluate(self, designs, model: ModelConstants, backend: str | None = None,
                 per_finger: bool = True, defer: bool = False, exact_failures: bool = True) -> "Verdict":
        """Judge designs (N, 9) under this formulation on ``model`` (applied first).

        ``backend`` is passed to :func:`uhex.evaluate` for the sampled check; the certified
        check follows ``UHEX_BACKEND`` as :func:`uhex.certify.certify` does.  ``per_finger=False``
        (the optimisers, on a finger population): the same verdict without the per-finger
        detail, certifying only what the verdict needs (:func:`.population.judge_population`).
        ``defer=True`` (a certified formulation): certify nothing yet; the designs that pass the
        sampled check are left *pending* (``Verdict.pending``; :mod:`uhex.optimisers.deferred`).
        ``exact_failures=False`` (a certified formulation): certify, but leave the designs that
        fail certification pending too, their violation unknown, when it would take the sampled
        μ check to know it (``certify(exact_failures=False)``): for a caller that needs to know
        only that they are infeasible (on a finger population, with ``per_finger=False``).
        """
        model = self.apply(model)
        designs = np.atleast_2d(np.asarray(designs, dtype=float))
        if self.population is not None:
            from .population import judge_population

            return judge_population(self, designs, model, self.population, backend, per_finger, defer,
                                    exact_failures)
        if self.certified and defer:
            # certify's own first step (its sampled check, on the backend it follows): what it
            # gives a design failing a sampled pose is this, and it certifies the others.
            ev = sampled_evaluate(designs, model)
            return Verdict.deferred(self.name, ev.feasible, ev.violation, ev.magnitude)
        if self.certified:
            from ..certify import certify

            options = self.options()
            res = certify(designs, model, options, exact_failures=exact_failures)
            if exact_failures or options.mu_min_deg <= 0:
                return Verdict(self.name, res.certified, res.violation, res.magnitude, res)
            failed = res.sampled_feasible & ~res.certified      # their sampled μ was not checked
            return Verdict(self.name, res.certified, np.where(failed, np.nan, res.violation), res.magnitude, res,
                           failed)
        ev = sampled_evaluate(designs, model, **({} if backend is None else {"backend": backend}))
        return Verdict(self.name, ev.feasible, ev.violation, ev.magnitude, ev)

    def as_dict(self) -> dict:
        """Plain JSON-able data (run records, ``--json`` outputs)."""
        d = {"name": self.name, "check": self.check, "description": self.description,
             "c1_limits": None if self.c1_limits is None else list(self.c1_limits),
             "c2_limits": None if self.c2_limits is None else list(self.c2_limits),
             "sweep_step_deg": self.sweep_step_deg}
        if self.certified:
            d.update(mu_min_deg=self.mu_min_deg, mu_angles=list(self.mu_angles), ratio_on=self.ratio_on)
        if self.population is not None:
            d["population"] = self.population.record()
        return {**d, "source": dict(self.source)}

    def label(self) -> str:
        """'certified' or 'paper (sweep 5°)': the name, with a changed sweep step."""
        label = self.name if self.sweep_step_deg is None else f"{self.name} (sweep {self.sweep_step_deg:g}°)"
        if self.population is not None:
            label += f", {len(self.population)} fingers of {self.population.name} ({self.population.aggregate.label})"
        return label


@dataclass
class Verdict:
    """Designs judged under a formulation: feasible, violation (0 ⇔ feasible), magnitude, and
    ``detail`` — the sampled :class:`~uhex.model.Evaluation` or the
    :class:`~uhex.certify.CertifiedResult` with the per-design information, or on a finger
    population the :class:`~uhex.problem.population.FingerVerdicts` (the three figures then
    being the population's)."""

    formulation: str
    feasible: np.ndarray
    violation: np.ndarray
    magnitude: np.ndarray
    detail: object
    #: Designs not judged yet (``evaluate(defer=True)``): sampled-feasible, to be certified;
    #: their ``feasible`` is False and ``violation`` NaN until then (None: every design judged).
    #: With ``evaluate(exact_failures=False)``: the designs known infeasible whose violation is not.
    pending: np.ndarray | None = None

    @classmethod
    def deferred(cls, formulation: str, pending, violation, magnitude) -> "Verdict":
        """The verdict of designs whose certification waits: the ``pending`` ones are those that
        passed the sampled check (``magnitude`` is theirs already); the others keep ``violation``."""
        pending = np.asarray(pending, dtype=bool).copy()
        violation = np.where(pending, np.nan, np.asarray(violation, dtype=float))
        return cls(formulation, np.zeros(len(pending), bool), violation, np.asarray(magnitude, dtype=float), None,
                   pending)


# --- reading formulations ---------------------------------------------------------------------

def _pair(value, where: str) -> tuple[float, float]:
    if not (isinstance(value, list) and len(value) == 2 and all(is_real(v) for v in value) and value[0] < value[1]):
        raise FormulationError(f"{where} must be [low, high] with low < high (mm), got {value!r}")
    return float(value[0]), float(value[1])


def formulation_from_table(name: str, table: dict, where: str) -> Formulation:
    """One table of a formulations file → :class:`Formulation` (bad data → FormulationError)."""
    known_table(table, name, _KEYS, where, FormulationError)
    check = table.get("check")
    if check not in CHECKS:
        raise FormulationError(f"{where}: [{name}].check must be one of {', '.join(CHECKS)}, got {check!r}")
    if check == "sampled":
        given = [k for k in _CERTIFIED_ONLY if k in table]
        if given:
            raise FormulationError(f"{where}: [{name}] is sampled; {', '.join(given)} apply to check = \"certified\" only")
    kw: dict = {}
    for k in ("c1_limits", "c2_limits"):
        if k in table:
            kw[k] = _pair(table[k], f"{where}: [{name}].{k}")
    try:
        if "sweep_step_deg" in table:
            kw["sweep_step_deg"] = real_number(table["sweep_step_deg"], f"{where}: [{name}].sweep_step_deg", 0.0, 90.0,
                                               open_lo=True)
        if "mu_min_deg" in table:
            kw["mu_min_deg"] = real_number(table["mu_min_deg"], f"{where}: [{name}].mu_min_deg", 0.0, 90.0)
    except UhexError as exc:
        raise FormulationError(str(exc)) from None
    if "mu_angles" in table:
        angles = table["mu_angles"]
        if not (isinstance(angles, list) and angles and all(a in ("A", "B", "J", "G") for a in angles)):
            raise FormulationError(f"{where}: [{name}].mu_angles must be a list of A, B, J, G, got {angles!r}")
        kw["mu_angles"] = tuple(angles)
    if "ratio_on" in table:
        if table["ratio_on"] not in ("torque", "direction"):
            raise FormulationError(f"{where}: [{name}].ratio_on must be torque or direction, got {table['ratio_on']!r}")
        kw["ratio_on"] = table["ratio_on"]
    source = table.get("source", {})
    if not isinstance(source, dict):
        raise FormulationError(f"{where}: [{name}].source must be a table of texts")
    return Formulation(name=name, check=check, description=str(table.get("description", "")), source=dict(source), **kw)


def shipped_formulations() -> dict[str, Formulation]:
    """The formulations of the shipped data file, by name."""
    text = resources.files("uhex.problem.data").joinpath(DATA_FILE).read_text()
    doc = parse_toml(text, f"formulations file {DATA_FILE!r}", FormulationError)
    return {name: formulation_from_table(name, t, DATA_FILE) for name, t in doc.items()}


def load_formulation(spec: "str | Formulation | None" = None, sweep_step_deg: float | None = None) -> Formulation:
    """A formulation by name (``paper``, ``certified``), ``FILE`` (its only table) or ``FILE:NAME``.

    ``None`` gives :data:`PAPER`; ``sweep_step_deg`` replaces the sampled sweep's step.
    """
    if isinstance(spec, Formulation):
        return spec.with_sweep_step(sweep_step_deg)
    spec = PAPER if spec is None else str(spec)
    shipped = shipped_formulations()
    if spec in shipped:
        return shipped[spec].with_sweep_step(sweep_step_deg)
    path, name = spec, None
    if not Path(spec).exists() and ":" in spec:
        path, name = spec.rsplit(":", 1)
    if not Path(path).exists():
        raise FormulationError(f"unknown formulation {spec!r} (expected {', '.join(shipped)}, FILE.toml or "
                               f"FILE.toml:NAME)")
    doc, _ = read_toml(path, "formulations file", FormulationError)
    tables = {k: v for k, v in doc.items()}
    if name is None:
        if len(tables) != 1:
            raise FormulationError(f"formulations file {path!r} has {len(tables)} tables "
                                   f"({', '.join(tables) or 'none'}); name one as {path}:NAME")
        name = next(iter(tables))
    if name not in tables:
        raise FormulationError(f"formulations file {path!r} has no table [{name}] (it has {', '.join(tables)})")
    return formulation_from_table(name, tables[name], repr(path)).with_sweep_step(sweep_step_deg)


# --- the certified formulation's numbers, derived ------------------------------------------------

def derive_certified(model: ModelConstants | None = None, base: Formulation | None = None) -> dict:
    """The certified formulation's windows and μ_min as :mod:`uhex.certify.windows` derives them.

    μ_min first (:func:`~uhex.certify.windows.transmission_threshold`), then the windows with
    the options of ``base`` (default: the shipped ``certified``) and that μ_min.
    """
    from ..certify import Options
    from ..certify.windows import continuous_windows, transmission_threshold
    from ..model.constants import load_model

    model = load_model() if model is None else model
    base = base or shipped_formulations()[CERTIFIED]
    mu = transmission_threshold(model, angles=tuple(base.mu_angles))
    options = Options(mu_min_deg=mu["mu_min_deg"], mu_angles=tuple(base.mu_angles), ratio_on=base.ratio_on)
    w = continuous_windows(model, options=options)
    return {"c1_limits": list(w["c1_limits"]), "c2_limits": list(w["c2_limits"]), "mu_min_deg": mu["mu_min_deg"],
            "margin_mm": w["margin_mm"], "c1_range": list(w["c1_range"]), "c2_range": list(w["c2_range"]),
            "certified": w["certified"], "mu_largest_deg": mu["largest"], "mu_angle": mu["angle"]}


if __name__ == "__main__":  # python -m uhex.problem.formulation --derive
    import json
    import sys

    if sys.argv[1:] != ["--derive"]:
        sys.exit("usage: python -m uhex.problem.formulation --derive")
    print(json.dumps(derive_certified(), indent=2))
