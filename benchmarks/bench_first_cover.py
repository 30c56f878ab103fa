"""Cells per certified run against the size of the certificate's first cover (``FIRST_CELL_DEG``).

    python benchmarks/bench_first_cover.py [--sizes 10,8,7.5,7,6.5,6] [--threads 2]

The workload is what the study certifies: the sampled-feasible designs that GA and BB-BC
runs at the paper's settings (300 × 50, seed 1, both experiments, ``certified`` formulation)
send to the certified check.  Each set is certified again with every first-cell size; the
script prints the cells enclosed, the seconds (one run each, after a warm-up) and whether the
certified designs are the same as with the first size.  Asserts nothing.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import uhex.certify
from uhex import backend
from uhex.certify import check
from uhex.model import load_model
from uhex.optimisers.runner import run_optimizer
from uhex.problem.formulation import load_formulation

RUNS = (("ga", "experiment2"), ("ga", "experiment1"), ("bbbc", "experiment2"), ("bbbc", "experiment1"))


def certified_workload(algorithm: str, space: str) -> np.ndarray:
    """The sampled-feasible designs one certified run sends to the cells, in order."""
    seen = []
    certify = uhex.certify.certify     # what the formulation calls

    def recording(designs, *args, **kwargs):
        res = certify(designs, *args, **kwargs)
        seen.append(np.atleast_2d(designs)[res.sampled_feasible])
        return res

    uhex.certify.certify = recording
    try:
        run_optimizer(algorithm, space, seed=1, formulation="certified")
    finally:
        uhex.certify.certify = certify
    return np.concatenate(seen)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10,8,7.5,7,6.5,6", help="first-cell sizes in degrees, comma-separated")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    backend.set_threads(args.threads)
    sizes = [float(s) for s in args.sizes.split(",")]
    formulation = load_formulation("certified")
    model, options = formulation.apply(load_model()), formulation.options()
    check.warm_up(model)
    total = dict.fromkeys(sizes, 0)
    print(f"{'run':18} {'designs':>8} {'first cell':>10} {'cells':>10} {'seconds':>8}  same certified set")
    for algorithm, space in RUNS:
        designs = certified_workload(algorithm, space)
        first = None
        for size in sizes:
            t0 = time.perf_counter()
            res = check.certify(designs, model, options, initial_cell_deg=size)
            seconds = time.perf_counter() - t0
            first = res.certified if first is None else first
            total[size] += int(res.cells.sum())
            print(f"{algorithm + ' ' + space:18} {len(designs):8d} {size:9.2f}° {int(res.cells.sum()):10,d} "
                  f"{seconds:8.2f}  {bool(np.array_equal(res.certified, first))}")
    print("cells over the four runs: " + ", ".join(f"{s:g}°: {n:,d}" for s, n in total.items()))


if __name__ == "__main__":
    main()
