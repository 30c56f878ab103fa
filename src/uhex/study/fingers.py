"""The study's finger-population section: the price of robustness (issue 10, ``docs/fingers.md``).

The robust optimum — GA × N and BB-BC × N on the experiment-2 space under the certified
formulation, the objective being the population's aggregate |τ| (default: the worst finger's)
and feasibility every finger's — against the single-finger optimum (the same runs on the model
file's finger), the latter evaluated on the population: the worst-finger |τ| of each, and how
many fingers the single-finger design fails.  Figures: |τ| per finger of both designs, and
both designs drawn on the smallest and on the largest finger.

:func:`finger_study` runs it all in one call, returning :class:`FingerStudy` (typed data plus
the figure paths); its budget is :class:`FingerConfig` (the full study: N = 20 runs of each
algorithm at the paper's population and generations; a certified run certifies a design only
where it passes the sampled check on every finger, on the five distinct Lp of the default
population).  In ``uhex reproduce`` it is the study section ``fingers``
(:mod:`uhex.study.sections`): the robust runs are stored one by one, the single-finger optimum
is the best certified experiment-2 run the study already made, and :func:`judge` compares them.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..model.constants import ModelConstants, load_model
from ..model.design import design_dict, design_vector
from ..model.fingers import Population, load_population
from ..optimisers.paper import N_GEN, POP_SIZE
from ..optimisers.runner import run_optimizer
from ..problem.formulation import load_formulation


@dataclass(frozen=True)
class FingerConfig:
    """What the section runs: ``runs`` seeds (``seed0`` on) of each algorithm, at ``pop_size`` × ``n_gen``."""

    runs: int = 20
    pop_size: int = POP_SIZE
    n_gen: int = N_GEN
    algorithms: tuple[str, ...] = ("ga", "bbbc")
    space: str = "experiment2"
    formulation: str = "certified"
    seed0: int = 0


@dataclass
class DesignOnFingers:
    """One design on the population: the population's verdict and each finger's."""

    label: str
    design: dict
    feasible: bool
    magnitude: float | None            # the population's aggregate |τ|
    worst_magnitude: float | None      # the worst finger's |τ|
    failed_fingers: list[str]          # names of the fingers it fails
    fingers: list[dict]                # per finger: name, Lp, Lm, feasible, magnitude, tau_mcp, tau_pip, failing


@dataclass
class FingerStudy:
    """The section's data: the population, the runs' bests, both designs on the fingers, figure paths."""

    config: dict
    population: dict                   # Population.record(): name, source, sha256, fingers
    robust_runs: list[dict]            # per run: algorithm, seed, feasible, magnitude (population's)
    single_runs: list[dict]            # per run on the model's finger (empty when the single design was given)
    robust: DesignOnFingers | None     # the best robust run's design (None: no run found one)
    single: DesignOnFingers | None     # the single-finger optimum on the population
    gain_worst: float | None           # robust − single worst-finger |τ| (N·mm), when both are defined
    price_nominal: float | None        # single − robust |τ| on the model file's own finger (N·mm)
    figures: dict = field(default_factory=dict)   # name → path

    def to_dict(self) -> dict:
        return asdict(self) | {"figures": {k: str(v) for k, v in self.figures.items()}}


def _runs(config: FingerConfig, model: ModelConstants, formulation) -> tuple[list[dict], np.ndarray | None]:
    """Every (algorithm, seed) run; their records and the best feasible design (None if none)."""
    records = [run_record(alg, seed, config, model, formulation) for alg in config.algorithms
               for seed in range(config.seed0, config.seed0 + config.runs)]
    return records, best_of(records)


def run_record(algorithm: str, seed: int, config: FingerConfig, model: ModelConstants, formulation) -> dict:
    """One run under ``formulation`` (with a population: the robust problem); its record, best design included."""
    r = run_optimizer(algorithm, config.space, model, seed, pop_size=config.pop_size, n_gen=config.n_gen,
                      formulation=formulation)
    return {"algorithm": algorithm, "seed": seed, "feasible": r.feasible, "magnitude": r.magnitude,
            "best_design": r.best_design, "evaluations": r.evaluations, "wall_time_s": r.wall_time_s}


def best_of(records: list[dict]) -> np.ndarray | None:
    """The best feasible design among run records (None if none is feasible)."""
    ok = [r for r in records if r["feasible"] and r["magnitude"] is not None]
    return design_vector(max(ok, key=lambda r: r["magnitude"])["best_design"]) if ok else None


def _on_fingers(label: str, x: np.ndarray, verdict, i: int) -> DesignOnFingers:
    rows = verdict.detail.fingers(i)
    mags = [f["magnitude"] for f in rows]
    worst = None if any(m is None for m in mags) else min(mags)
    mag = float(verdict.magnitude[i])
    return DesignOnFingers(label, design_dict(x), bool(verdict.feasible[i]), mag if np.isfinite(mag) else None, worst,
                           [f["name"] for f in rows if not f["feasible"]], rows)


def finger_study(out_dir: str | Path, config: FingerConfig = FingerConfig(), model: ModelConstants | None = None,
                 population: Population | str | None = None, single_design=None) -> FingerStudy:
    """Run the section and write its figures under ``out_dir``.

    ``population``: a :class:`Population`, a file or None (the default population);
    ``single_design``: the single-finger optimum (a 9-vector or a design dict), when the study
    has it already (e.g. its stored certified experiment-2 best); else the same runs are made
    on the model's own finger.
    """
    from .figures_fingers import finger_figures

    model = load_model() if model is None else model
    population = load_population(population)
    base = load_formulation(config.formulation)
    robust_runs, robust_x = _runs(config, model, base.with_population(population))
    single_runs = []
    if single_design is None:
        single_runs, single_x = _runs(config, model, base)
    else:
        single_x = design_vector(single_design) if isinstance(single_design, dict) else np.asarray(single_design, float)
    study = judge(config, model, population, robust_runs, robust_x, single_x, single_runs)
    study.figures = finger_figures(Path(out_dir), population, base.apply(model), study.robust, study.single)
    return study


def judge(config: FingerConfig, model: ModelConstants, population: Population, robust_runs: list[dict],
          robust_x, single_x, single_runs=()) -> FingerStudy:
    """Both optima on the population (no figures): worst-finger |τ|, failed fingers, the price of robustness."""
    base = load_formulation(config.formulation)
    pick = [(label, x) for label, x in (("robust optimum", robust_x), ("single-finger optimum", single_x))
            if x is not None]
    verdict = base.with_population(population).evaluate(np.array([x for _, x in pick]), model) if pick else None
    judged = {label: _on_fingers(label, x, verdict, i) for i, (label, x) in enumerate(pick)}
    robust, single = judged.get("robust optimum"), judged.get("single-finger optimum")
    gain_worst = price_nominal = None
    if robust is not None and single is not None:
        if robust.worst_magnitude is not None and single.worst_magnitude is not None:
            gain_worst = robust.worst_magnitude - single.worst_magnitude
        nominal = base.evaluate(np.array([robust_x, single_x]), model)
        if nominal.feasible.all():
            price_nominal = float(nominal.magnitude[1] - nominal.magnitude[0])
    return FingerStudy(config=asdict(config), population=population.record(), robust_runs=list(robust_runs),
                       single_runs=list(single_runs), robust=robust, single=single, gain_worst=gain_worst,
                       price_nominal=price_nominal)
