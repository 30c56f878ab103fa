"""Designs per second of the certified check on random experiment-2 designs; one certified GA run.

    python benchmarks/bench_certified.py [--designs 20000] [--repeats 3] [--ratio-on torque|direction]
                                         [--formulation certified] [--ga N] [--fingers FILE|default]

Designs are uniform in the experiment-2 bounds (most are sampled-infeasible and leave after
the sampled check).  Prints, as medians over ``--repeats`` timed runs after one warm-up run:
the sampled check alone, the whole certified check, and the certification time per
sampled-feasible design; plus the median and maximum number of cells per certified design.
``--formulation NAME`` checks under that formulation (its windows, μ_min and ratio rule)
instead of the shipped model with ``--ratio-on``.  ``--ga N`` also times N GA runs at the
paper's settings (300 × 50, experiment 2, seed 1) under the ``certified`` formulation
(median, after a short warm-up run); with ``--fingers FILE|default`` also N robust GA and
N robust BB-BC runs on that finger population.  Asserts nothing.
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from uhex import backend, evaluate
from uhex.certify import Options, certify
from uhex.model import load_model
from uhex.problem.formulation import load_formulation
from uhex.problem.spaces import get_space


def random_designs(n: int, seed: int) -> np.ndarray:
    s = get_space("experiment2")
    return s.full(s.lower + (s.upper - s.lower) * np.random.default_rng(seed).random((n, s.n_var)))


def median_time(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def ga_seconds(repeats: int, fingers: str | None = None, algorithm: str = "ga") -> float:
    """Median wall time of one certified run at the paper's settings (300 × 50, experiment 2);
    with ``fingers`` (a population file or "default") the robust run on that population."""
    from uhex.model.fingers import load_population
    from uhex.optimisers.runner import run_optimizer

    formulation = load_formulation("certified")
    if fingers:
        formulation = formulation.with_population(load_population(fingers))
    run_optimizer(algorithm, "experiment2", seed=1, pop_size=20, n_gen=2, formulation=formulation)  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run_optimizer(algorithm, "experiment2", seed=1, pop_size=300, n_gen=50, formulation=formulation)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--ratio-on", default="torque", choices=("torque", "direction"))
    ap.add_argument("--formulation", default=None, help="a certified formulation (e.g. certified) instead of --ratio-on")
    ap.add_argument("--ga", type=int, default=0, metavar="N", help="also time N certified GA runs at 300 x 50 (median)")
    ap.add_argument("--threads", type=int, default=1, help="threads of the compiled kernels (default 1: per core)")
    ap.add_argument("--fingers", default=None, metavar="FILE|default",
                    help="also time the robust GA and BB-BC runs on this finger population (with --ga)")
    args = ap.parse_args()
    backend.set_threads(args.threads)
    model = load_model()
    if args.formulation:
        f = load_formulation(args.formulation)
        model, options, label = f.apply(model), f.options(), f"formulation {f.name}"
    else:
        options, label = Options(ratio_on=args.ratio_on), f"shipped model, ratio on {args.ratio_on}"
    x = random_designs(args.designs, 0)
    n_feasible = int(evaluate(x, model).feasible.sum())
    t_sampled = median_time(lambda: evaluate(x, model), args.repeats)
    t_cert = median_time(lambda: certify(x, model, options), args.repeats)
    res = certify(x, model, options)
    cells = res.cells[res.certified]
    print(f"designs: {args.designs} random experiment-2, {n_feasible} sampled-feasible, "
          f"{int(res.certified.sum())} certified ({label}); threads: {args.threads}")
    print(f"sampled check:   {args.designs / t_sampled:12,.0f} designs/s  ({t_sampled:.3f} s)")
    print(f"certified check: {args.designs / t_cert:12,.0f} designs/s  ({t_cert:.3f} s)")
    if n_feasible:
        print(f"certification per sampled-feasible design: {(t_cert - t_sampled) / n_feasible * 1e3:.2f} ms")
    if len(cells):
        print(f"cells per certified design: median {int(np.median(cells))}, max {int(cells.max())}")
    if args.ga:
        print(f"one certified GA run, 300 x 50, experiment 2: {ga_seconds(args.ga):.1f} s (median of {args.ga})")
        if args.fingers:
            for algorithm in ("ga", "bbbc"):
                print(f"one robust certified {algorithm} run on the {args.fingers} finger population, 300 x 50, "
                      f"experiment 2: {ga_seconds(args.ga, args.fingers, algorithm):.1f} s (median of {args.ga})")


if __name__ == "__main__":
    main()
