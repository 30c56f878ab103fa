"""Multi-objective benchmark: NSGA-II, NSGA-III and MO-BBBC on U-HEx, and on pymoo's test problems.

    python benchmarks/bench_pareto.py                      # 3 seeds, experiment 2, 100 × 100
    python benchmarks/bench_pareto.py --seeds 20 --pop 100 --generations 100 --json bench.json
    python benchmarks/bench_pareto.py --formulation certified --threads 1 --no-test-problems

U-HEx part: for each algorithm on ``--space`` with (magnitude, stroke, size), per seed, the
front's size, its hypervolume under one normalisation for all runs (uhex.study.pareto) and
the wall time; then mean ± sd and Welch's test of NSGA-II against MO-BBBC.  ``--formulation``
(default: the paper's sampled check, as ``run_pareto``'s own default) judges the designs under
that formulation, as the study's Pareto section does with ``certified``.  Test-problem part:
hypervolume relative to ``pareto_front()`` on ZDT1, ZDT2, DTLZ2 at the budgets of
tests/test_mobbbc.py.  Prints markdown; asserts nothing.  Timings depend on the machine and
on the evaluator behind ``uhex.evaluate``; the script prints the machine.
"""
from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time

from uhex import jsonio
from uhex.study.pareto import compare


def uhex_part(args) -> dict:
    algorithms = tuple(args.algorithms.split(","))
    seeds = range(1, args.seeds + 1)
    t0 = time.perf_counter()
    model = violation = None
    if args.formulation:
        from uhex.model import load_model
        from uhex.problem.formulation import load_formulation
        from uhex.problem.multi import formulation_violation

        formulation = load_formulation(args.formulation)
        model = formulation.apply(load_model())
        violation = formulation_violation(formulation, model)
    study = compare(algorithms, seeds, args.space,
                    "magnitude,stroke,size", model, pop_size=args.pop, n_gen=args.generations,
                    progress=lambda a, s: print(f"  {a} seed {s} done", file=sys.stderr), violation=violation)
    print(f"\n## U-HEx, {args.space}, magnitude/stroke/size, {args.pop} × {args.generations}, "
          f"{args.seeds} seeds, formulation {args.formulation or 'paper'}, {args.threads or 'default'} threads "
          f"({time.perf_counter() - t0:.0f} s in all)\n")
    print("| algorithm | hypervolume mean ± sd | front size (mean) | wall s (median) | converged at s (mean) |")
    print("|---|---|---|---|---|")
    summary = study.summary()
    for a in algorithms:
        runs, s = study.runs[a], summary[a]
        conv = s["convergence_s_mean"]
        print(f"| {a} | {s['hypervolume_mean']:.4f} ± {s['hypervolume_sd'] or 0:.4f} | "
              f"{statistics.mean(len(r.values) for r in runs):.1f} | "
              f"{statistics.median(r.wall_time_s for r in runs):.2f} | {'—' if conv is None else f'{conv:.2f}'} |")
    if summary["welch"]:
        print(f"\nWelch ({algorithms[0]} vs {algorithms[1]}): {summary['welch']}")
    return summary


def test_problem_part() -> dict:
    sys.path.insert(0, "tests")
    from test_mobbbc import BUDGETS, hv_ratio

    print("\n## pymoo test problems: hypervolume / hypervolume of pareto_front() (seed 1)\n")
    print("| problem | algorithm | pop × generations | HV ratio | wall s |")
    print("|---|---|---|---|---|")
    out = {}
    for problem, budgets in BUDGETS.items():
        for algorithm, (pop, gens) in budgets.items():
            t0 = time.perf_counter()
            ratio = hv_ratio(problem, algorithm, seed=1)
            out[f"{problem}/{algorithm}"] = ratio
            print(f"| {problem} | {algorithm} | {pop} × {gens} | {ratio:.4f} | {time.perf_counter() - t0:.1f} |")
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--space", default="experiment2")
    p.add_argument("--pop", type=int, default=100)
    p.add_argument("--generations", type=int, default=100)
    p.add_argument("--algorithms", default="nsga2,mobbbc", help="two of nsga2, nsga3, mobbbc (the Welch pair)")
    p.add_argument("--formulation", default=None, help="paper or certified (default: run_pareto's, the paper's)")
    p.add_argument("--threads", type=int, default=None, help="numba threads (default: numba's)")
    p.add_argument("--no-test-problems", action="store_true", help="the U-HEx part only")
    p.add_argument("--json", metavar="FILE")
    args = p.parse_args()
    if args.threads:
        from uhex import backend

        backend.set_threads(args.threads)
    if args.formulation == "certified":
        import uhex.certify

        uhex.certify.warm_up()   # the compile outside the timed runs
    print(f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}")
    result = {"uhex": uhex_part(args), "test_problems": None if args.no_test_problems else test_problem_part()}
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            fh.write(jsonio.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
