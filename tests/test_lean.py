"""The lean GA and BB-BC generations (arrays, one batch evaluation) give pymoo's runs bit for bit.

Three references: pymoo's own operators and evaluator on populations of individuals, the
same algorithms run with ``lean=False`` (pymoo's populations throughout), and the records of
same-seed runs stored before the lean generations were written (``data/lean_reference_runs.json``).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from pymoo.core.evaluator import Evaluator
from pymoo.core.population import Population
from pymoo.optimize import minimize

from uhex.model import load_model
from uhex.optimisers.bbbc import BBBC
from uhex.optimisers.ga import PaperGA
from pymoo.operators.mutation.pm import PM

from uhex.optimisers.operators import BLXAlpha, crossover_arrays, polynomial_mutation
from uhex.optimisers.population import ArrayPopulation, BatchEvaluator
from uhex.optimisers.runner import RunRecorder, run_optimizer
from uhex.problem.problem import UHexProblem

from test_operators import Box

REFERENCE = Path(__file__).parent / "data" / "lean_reference_runs.json"


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def problem(model):
    return UHexProblem("experiment2", model)


def random_designs(problem, n, seed):
    rng = np.random.default_rng(seed)
    return problem.xl + (problem.xu - problem.xl) * rng.random((n, problem.n_var))


@pytest.mark.parametrize("prob", [1.0, 0.6])
def test_crossover_on_arrays_is_pymoos_crossover(problem, prob):
    X = random_designs(problem, 40, 1)
    M = np.random.default_rng(2).integers(0, 40, size=(20, 2))
    cx = BLXAlpha(prob=prob)
    expected = cx.do(problem, Population.new("X", X)[M], random_state=np.random.default_rng(5)).get("X")
    got = crossover_arrays(cx, problem, X[M].swapaxes(0, 1), np.random.default_rng(5))
    assert np.array_equal(got, expected)


@pytest.mark.parametrize("prob, prob_var, at_least_once", [(0.2, None, True), (0.9, 0.5, True), (0.5, 0.1, False),
                                                          (1.0, None, True), (0.0, None, True)])
@pytest.mark.parametrize("seed", [7, 8, 9])
def test_mutation_on_arrays_is_pymoos_mutation(problem, prob, prob_var, at_least_once, seed):
    X = random_designs(problem, 300, seed)
    X[:5] = problem.xl   # genes at the bounds
    X[5:10] = problem.xu
    settings = dict(prob=prob, eta=20.0, prob_var=prob_var, at_least_once=at_least_once)
    rng, reference = np.random.default_rng(seed), np.random.default_rng(seed)
    expected = PM(**settings).do(problem, Population.new("X", X), random_state=reference).get("X")
    got = polynomial_mutation(**settings).mutate(problem, X, rng)
    assert np.array_equal(got, expected) and rng.random() == reference.random()   # and the same draws
    assert np.array_equal(got, X) == (prob == 0.0)


def test_mutation_on_arrays_skips_fixed_variables_as_pymoo_does():
    box = Box(n=4)
    box.xl[2] = box.xu[2] = 3.0
    X = np.random.default_rng(1).uniform(-10, 10, (200, 4))
    X[:, 2] = 3.0
    settings = dict(prob=0.7, eta=20.0, prob_var=0.6, at_least_once=True)
    expected = PM(**settings).do(box, Population.new("X", X), random_state=np.random.default_rng(2))
    got = polynomial_mutation(**settings).mutate(box, X, np.random.default_rng(2))
    assert np.array_equal(got, expected.get("X")) and np.all(got[:, 2] == 3.0)


def test_batch_evaluation_gives_pymoos_values(problem):
    X = random_designs(problem, 300, 4)
    reference = Population.new("X", X)
    Evaluator().eval(problem, reference)
    pop = ArrayPopulation(X)
    evaluator = BatchEvaluator()
    evaluator.eval(problem, pop)
    assert evaluator.n_eval == 300
    assert 0 < pop.get("feas").sum() < 300  # both kinds present
    for key in ("F", "G", "H", "CV", "FEAS", "f", "cv", "feas", "magnitude"):
        a, b = pop.get(key), reference.get(key)
        assert a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), key
    evaluator.eval(problem, pop)  # already evaluated: skipped, as pymoo skips
    assert evaluator.n_eval == 300


def test_array_population_indexes_merges_and_converts():
    pop = ArrayPopulation.new("X", np.arange(12.0).reshape(6, 2), "F", np.arange(6.0)[:, None])
    assert len(pop) == 6 and pop[4].X.tolist() == [8.0, 9.0] and pop[4].f == 4.0
    part = pop[np.array([5, 0])]
    assert part.get("F")[:, 0].tolist() == [5.0, 0.0]
    assert len(pop[pop.get("F")[:, 0] > 2]) == 3
    merged = ArrayPopulation.merge(pop, part)
    assert len(merged) == 8 and merged.get("X")[-1].tolist() == [0.0, 1.0]
    pop[1] = part[0]
    assert pop.get("X")[1].tolist() == [10.0, 11.0]
    assert pop.set("n_gen", 3).get("n_gen").tolist() == [3] * 6
    individuals = pop.to_population()
    assert np.array_equal(individuals.get("X"), pop.get("X")) and np.array_equal(individuals.get("F"), pop.get("F"))
    with pytest.raises(KeyError):
        pop.get("G")
    assert not hasattr(pop[0], "G")


def record(problem, algorithm, seed):
    seen = RunRecorder()
    minimize(problem, algorithm, seed=seed, callback=seen, copy_algorithm=False)
    return (seen.history, seen.history_violation, seen.history_evaluations, seen.best_f,
            None if seen.best_design_x is None else seen.best_design_x.tolist())


@pytest.mark.parametrize("make", [
    lambda lean: PaperGA(pop_size=30, n_gen=8, lean=lean),
    lambda lean: PaperGA(pop_size=31, n_gen=6, crossover_prob=0.5, mutation_prob=0.9, lean=lean),
    lambda lean: BBBC(pop_size=30, n_gen=8, lean=lean),
    lambda lean: BBBC(pop_size=30, n_gen=8, crunch="center_of_mass", lean=lean),
    lambda lean: BBBC(pop_size=30, n_gen=8, elitism=True, lean=lean),
], ids=["ga", "ga-odd-pop", "bbbc", "bbbc-com", "bbbc-elitism"])
@pytest.mark.parametrize("on", ["uhex", "box"])
def test_lean_run_is_the_pymoo_run(make, on, model):
    problem = UHexProblem("experiment2", model) if on == "uhex" else Box(n=3)
    for seed in (1, 6):
        assert record(problem, make(True), seed) == record(problem, make(False), seed)
    lean = make(True)
    res = minimize(problem, lean, seed=1, copy_algorithm=False)
    assert isinstance(lean.pop, ArrayPopulation) and res.X.shape == (problem.n_var,)


def test_duplicate_elimination_keeps_pymoos_populations(model):
    ga = PaperGA(pop_size=20, n_gen=3, eliminate_duplicates=True)
    minimize(UHexProblem("experiment2", model), ga, seed=2, copy_algorithm=False)
    assert not ga.lean and isinstance(ga.pop, Population)


def test_runs_match_the_records_stored_before_the_lean_generations():
    """The records were made on the earlier model (before the shipped one's transmission requirement).

    Counts and verdicts are compared exactly, every length and magnitude to 1e-12 relative:
    glibc's libm and numpy pick their sin, cos, atan2 and power by the CPU's instructions (FMA,
    vector widths), so the last bit of a number can differ between machines (on an AMD EPYC,
    against the machine that stored the records, 1.4e-14 relative at most), while the run, its
    every decision, is the same.  On one machine a seed's run is the same bit for bit."""
    from certified_designs import EARLIER_MODEL as model

    stored = json.loads(REFERENCE.read_text())["runs"]
    assert {(r["algorithm"], r["space"]) for r in stored} == {(a, s) for a in ("ga", "bbbc")
                                                              for s in ("experiment1", "experiment2")}
    for run in stored:
        r = run_optimizer(run["algorithm"], run["space"], model, run["seed"], pop_size=run["pop_size"],
                          n_gen=run["n_gen"], **run["params"]).to_dict()
        where = (run["algorithm"], run["space"], run["params"])
        for key, expected in run["record"].items():
            assert _same_to_the_last_bits(r[key], expected), where + (key,)


def _same_to_the_last_bits(got, want) -> bool:
    """Equal, numbers to 1e-12 relative (None and NaN only where the other has them)."""
    if isinstance(want, dict):
        return isinstance(got, dict) and got.keys() == want.keys() and all(
            _same_to_the_last_bits(got[k], want[k]) for k in want)
    if isinstance(want, list):
        return isinstance(got, list) and len(got) == len(want) and all(map(_same_to_the_last_bits, got, want))
    if isinstance(want, float) and not isinstance(got, bool) and isinstance(got, (int, float)):
        return (np.isnan(got) and np.isnan(want)) or abs(got - want) <= 1e-12 * abs(want)
    return got == want
