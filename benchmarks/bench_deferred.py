"""Deferred certification against certifying every design: the same certified runs, cells and seconds.

    python benchmarks/bench_deferred.py [--seed 1] [--threads 1] [--fingers FILE|default] [--pareto]

Runs the paper's GA and BB-BC (300 × 50) on both spaces under the ``certified`` formulation
twice, in turn: as shipped (survival and the crunch certify what they read,
``uhex.optimisers.deferred``) and with every design certified at evaluation.  ``--pareto``:
NSGA-II and MO-BBBC instead, as the study's Pareto section runs them (experiment 2, 100 × 100,
magnitude, stroke and size), the fronts compared.  Prints per run the
pose cells enclosed (``certify``'s own count), the designs certified and the wall time of each,
and whether the two run records are the same (they must be; timings aside).  Asserts nothing.
"""
from __future__ import annotations

import argparse
import time

import uhex.certify
from uhex import backend
from uhex.optimisers import population
from uhex.optimisers.runner import run_optimizer
from uhex.problem.formulation import load_formulation

_count = {"cells": 0, "designs": 0}


def _counting(certify):
    def counted(*args, **kwargs):
        res = certify(*args, **kwargs)
        _count["cells"] += int(res.cells.sum())
        _count["designs"] += int(res.sampled_feasible.sum())
        return res
    return counted


def _run(algorithm, space, formulation, seed, defer: bool):
    init = population.BatchEvaluator.__init__
    if not defer:
        population.BatchEvaluator.__init__ = lambda self, *a, defer=False, **k: init(self, *a, **k)
    _count.update(cells=0, designs=0)
    try:
        t0 = time.perf_counter()
        result = run_optimizer(algorithm, space, seed=seed, pop_size=300, n_gen=50, formulation=formulation)
        return result, time.perf_counter() - t0, dict(_count)
    finally:
        population.BatchEvaluator.__init__ = init


def _pareto_run(algorithm, model, formulation, seed, defer: bool):
    from uhex.optimisers.pareto import run_pareto
    from uhex.problem.multi import MultiObjectiveProblem, formulation_violation

    can_defer = MultiObjectiveProblem.can_defer
    if not defer:
        MultiObjectiveProblem.can_defer = property(lambda self: False)
    _count.update(cells=0, designs=0)
    try:
        t0 = time.perf_counter()
        result = run_pareto(algorithm, "experiment2", "magnitude,stroke,size", model, seed, pop_size=100, n_gen=100,
                            violation=formulation_violation(formulation, model), history=True)
        return result, time.perf_counter() - t0, dict(_count)
    finally:
        MultiObjectiveProblem.can_defer = can_defer


def _same_front(a, b) -> bool:
    untimed = [{k: v for k, v in r.to_dict().items() if k not in ("wall_time_s", "history")} for r in (a, b)]
    return untimed[0] == untimed[1] and [h[1:] for h in a.to_dict()["history"]] == \
        [h[1:] for h in b.to_dict()["history"]]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--fingers", default=None, metavar="FILE|default", help="robust runs on this finger population")
    ap.add_argument("--pareto", action="store_true", help="NSGA-II and MO-BBBC (the study's Pareto section) instead")
    args = ap.parse_args()
    backend.set_threads(args.threads)
    formulation = load_formulation("certified")
    if args.fingers:
        from uhex.model.fingers import load_population
        formulation = formulation.with_population(load_population(args.fingers))
    uhex.certify.certify = _counting(uhex.certify.certify)   # formulations import it at each call
    run_optimizer("ga", "experiment2", seed=1, pop_size=20, n_gen=2, formulation=formulation)  # warm-up
    print(f"{'run':<22} {'cells, all':>12} {'cells, deferred':>16} {'designs':>15} {'s, all':>7} {'s, deferred':>12}  same")
    if args.pareto:
        from uhex.model import load_model
        model = formulation.apply(load_model())
        for algorithm in ("nsga2", "mobbbc"):
            full, t_full, n_full = _pareto_run(algorithm, model, formulation, args.seed, defer=False)
            lazy, t_lazy, n_lazy = _pareto_run(algorithm, model, formulation, args.seed, defer=True)
            print(f"{algorithm + ', experiment2':<22} {n_full['cells']:>12,} {n_lazy['cells']:>9,} "
                  f"({n_lazy['cells'] / max(1, n_full['cells']):4.0%}) {n_full['designs']:>6,} → {n_lazy['designs']:<6,} "
                  f"{t_full:>7.2f} {t_lazy:>12.2f}  {_same_front(full, lazy)}")
        return
    for space in ("experiment1", "experiment2"):
        for algorithm in ("ga", "bbbc"):
            full, t_full, n_full = _run(algorithm, space, formulation, args.seed, defer=False)
            lazy, t_lazy, n_lazy = _run(algorithm, space, formulation, args.seed, defer=True)
            same = ({k: v for k, v in full.to_dict().items() if "time" not in k}
                    == {k: v for k, v in lazy.to_dict().items() if "time" not in k})
            print(f"{algorithm + ', ' + space:<22} {n_full['cells']:>12,} {n_lazy['cells']:>9,} ({n_lazy['cells'] / max(1, n_full['cells']):4.0%})"
                  f" {n_full['designs']:>6,} → {n_lazy['designs']:<6,} {t_full:>7.2f} {t_lazy:>12.2f}  {same}")


if __name__ == "__main__":
    main()
