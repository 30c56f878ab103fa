"""The multi-objective study (issue 11, item 4): NSGA-II against MO-BBBC over seeds.

:func:`compare` runs each algorithm once per seed on one space and set of objectives (the
issue's: experiment 2; magnitude, stroke, size; 20 seeds) and reports, per algorithm, the
hypervolume (mean ± sd), Welch's t-test between the two (the paper's test for two groups,
:func:`uhex.study.stats.welch_test`), the run time to convergence of the hypervolume, and the
merged front; :func:`compare_runs` does the same for runs already made (the study section
``pareto`` of ``uhex reproduce``, :mod:`uhex.study.sections`, whose runs are stored one by one).
:func:`figure` draws the merged front and the hypervolume per run.

Comparable hypervolumes: every run's front is normalised by the same bounds — the ideal and
nadir points of the union of all runs' final fronts — and measured with pymoo's HV at the
reference point 1.1 per coordinate (:func:`uhex.optimisers.pareto.hypervolume`).

Convergence: the wall time of the first generation from which the run's hypervolume (of that
generation's feasible non-dominated set, same normalisation) stays ≥ 99 % of its final value.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import UhexError
from ..optimisers.pareto import ParetoResult, hypervolume, non_dominated, run_pareto
from .stats import TwoSample, summarise, welch_test

#: a run has converged once its hypervolume stays at this fraction of its final value
CONVERGED = 0.99


@dataclass
class ParetoStudy:
    runs: dict[str, list[ParetoResult]]          # algorithm → one result per seed
    ideal: np.ndarray
    nadir: np.ndarray
    hypervolumes: dict[str, list[float]]
    convergence_s: dict[str, list[float | None]]
    test: TwoSample | None
    merged: list[tuple[str, int, int]]           # (algorithm, seed, front row) of the merged front

    def summary(self) -> dict:
        out = {}
        for name, hv in self.hypervolumes.items():
            s = summarise(hv, name)
            conv = [c for c in self.convergence_s[name] if c is not None]
            out[name] = {"hypervolume_mean": s.mean, "hypervolume_sd": s.sd, "runs": s.n,
                         "convergence_s_mean": float(np.mean(conv)) if conv else None,
                         "merged_front_members": sum(1 for a, _, _ in self.merged if a == name)}
        out["welch"] = None if self.test is None else self.test.format()
        return out


def convergence_time(history, ideal, nadir) -> float | None:
    """Seconds until the hypervolume stays ≥ CONVERGED × its final value (None without a record)."""
    if not history:
        return None
    hv = np.array([hypervolume(F, ideal, nadir) if len(F) else 0.0 for _, _, F in history])
    if hv[-1] <= 0:
        return None
    below = np.nonzero(hv < CONVERGED * hv[-1])[0]
    first = 0 if len(below) == 0 else int(below[-1]) + 1
    return float(history[first][0])


def compare(algorithms=("nsga2", "mobbbc"), seeds=range(20), space="experiment2",
            objectives="magnitude,stroke,size", model=None, *, pop_size: int = 100, n_gen: int = 100,
            progress=None, violation=None) -> ParetoStudy:
    """Run every algorithm once per seed and compare them (see the module docstring);
    ``violation``: the constraint formulation (:func:`~uhex.optimisers.pareto.run_pareto`)."""
    runs: dict[str, list[ParetoResult]] = {a: [] for a in algorithms}
    for a in algorithms:
        for seed in seeds:
            runs[a].append(run_pareto(a, space, objectives, model, seed, pop_size=pop_size, n_gen=n_gen,
                                      history=True, violation=violation))
            if progress is not None:
                progress(a, seed)
    return compare_runs(runs)


def compare_runs(runs: dict[str, list[ParetoResult]]) -> ParetoStudy:
    """Hypervolumes under one normalisation, Welch's test and the merged front of ``runs`` (algorithm → runs)."""
    algorithms = list(runs)
    every = [(a, r) for a in algorithms for r in runs[a] if len(r.values)]
    if not every:
        raise UhexError("no run found a feasible design: there is no front to compare")
    stacked = np.vstack([r.Fmin for _, r in every])
    ideal, nadir = stacked.min(axis=0), stacked.max(axis=0)
    hvs = {a: [hypervolume(r.Fmin, ideal, nadir) for r in runs[a]] for a in algorithms}
    conv = {a: [convergence_time(r.history, ideal, nadir) for r in runs[a]] for a in algorithms}
    tags = [(a, r.seed, i) for a, r in every for i in range(len(r.values))]
    merged = [tags[i] for i in non_dominated(stacked)]
    test = welch_test(hvs[algorithms[0]], hvs[algorithms[1]], algorithms[0], algorithms[1], "hypervolume") \
        if len(algorithms) == 2 else None
    return ParetoStudy(runs, ideal, nadir, hvs, conv, test, merged)


def figure(study: ParetoStudy, path) -> Path:
    """The merged front (pairwise objectives, by algorithm) and a box plot of the hypervolumes."""
    import matplotlib.pyplot as plt

    from ..viz import pareto as figures

    objectives = next(r for rs in study.runs.values() for r in rs).objectives
    by_alg = {}
    for a, seed, row in study.merged:
        r = next(r for r in study.runs[a] if r.seed == seed)
        by_alg.setdefault(a, []).append(r.values[row])
    path = Path(path)
    figures.scatter([(a, np.array(v)) for a, v in by_alg.items()], objectives, path.with_name(path.stem + "-front.png"))
    fig, ax = plt.subplots(figsize=(4.5, 4))
    names = list(study.hypervolumes)
    ax.boxplot([study.hypervolumes[a] for a in names])
    ax.set_xticks(range(1, len(names) + 1), names)
    ax.set_ylabel("hypervolume (common normalisation, reference 1.1)")
    ax.set_title(study.test.format() if study.test is not None else "")
    return figures.save(fig, path)
