"""Deferred certification (uhex.optimisers.deferred): the runs are those of full evaluation.

The paper's GA and BB-BC leave the certification of sampled-feasible designs pending and
certify only what survival and the crunch read; here every run is also made with every design
certified at evaluation, and the two records must be the same, field by field.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import uhex.optimisers.population as population
from uhex.model.fingers import load_population
from uhex.optimisers import deb
from uhex.optimisers.deferred import BATCH, pending_rows, settle
from uhex.optimisers.population import ArrayPopulation, violation
from uhex.optimisers.runner import run_optimizer
from uhex.problem.formulation import load_formulation

CERTIFIED = load_formulation("certified")


def _record(result) -> dict:
    return {k: v for k, v in result.to_dict().items() if "time" not in k}


class _Count:
    """Counts the designs certified through ``UHexProblem.judge`` (deferred certification)."""

    def __init__(self, monkeypatch):
        from uhex.problem.problem import UHexProblem

        self.judged = 0
        judge = UHexProblem.judge

        def counted(problem, X, **kwargs):
            self.judged += len(X)
            return judge(problem, X, **kwargs)
        monkeypatch.setattr(UHexProblem, "judge", counted)


def _full_evaluation(monkeypatch):
    """Every BatchEvaluator judges every design at evaluation (no deferral)."""
    init = population.BatchEvaluator.__init__

    def undeferred(self, *args, defer=False, **kwargs):
        init(self, *args, **kwargs)
    monkeypatch.setattr(population.BatchEvaluator, "__init__", undeferred)


@pytest.mark.parametrize("algorithm, space, params, fingers, seed", [
    ("ga", "experiment1", {}, None, 3),
    ("ga", "experiment2", {}, None, 3),
    ("bbbc", "experiment1", {}, None, 3),
    ("bbbc", "experiment2", {}, None, 3),
    ("bbbc", "experiment2", {"crunch": "center_of_mass"}, None, 3),
    ("bbbc", "experiment2", {"elitism": True}, None, 3),
    ("ga", "experiment2", {}, "default", 2),     # (seeds whose small robust runs find a feasible design)
    ("bbbc", "experiment2", {}, "default", 3),
])
def test_deferred_certification_gives_the_run_of_full_evaluation(monkeypatch, algorithm, space, params, fingers,
                                                                 seed):
    formulation = CERTIFIED if fingers is None else CERTIFIED.with_population(load_population(fingers))
    kwargs = dict(seed=seed, pop_size=80, n_gen=15, formulation=formulation, **params)
    with monkeypatch.context() as m:
        count = _Count(m)
        deferred = run_optimizer(algorithm, space, **kwargs)
        judged = count.judged
    _full_evaluation(monkeypatch)
    full = run_optimizer(algorithm, space, **kwargs)
    assert _record(deferred) == _record(full)
    assert deferred.feasible
    # Deferral certifies fewer designs than the run evaluates where the crunch reads only the best.
    if algorithm == "bbbc" and not params:
        assert judged < deferred.evaluations / 4


def test_the_paper_formulation_leaves_nothing_pending():
    from uhex.problem.problem import UHexProblem

    problem = UHexProblem("experiment2", formulation="paper")
    out = problem.evaluate(np.full((3, problem.n_var), 0.5) * (problem.xl + problem.xu), defer=True,
                           return_as_dictionary=True)
    assert "pending" not in out


def test_a_bbbc_result_population_is_fully_judged():
    from pymoo.optimize import minimize

    from uhex.optimisers.bbbc import BBBC
    from uhex.problem.problem import UHexProblem

    problem = UHexProblem("experiment2", formulation=CERTIFIED)
    res = minimize(problem, BBBC(pop_size=60, n_gen=5), seed=1, verbose=False)
    assert not len(pending_rows(res.algorithm.pop))
    expected = problem.judge(res.pop.get("X"))
    assert np.array_equal(res.pop.get("G"), expected["G"])


# --- settle on a synthetic problem ----------------------------------------------------------------

class _Truth:
    """A problem whose every verdict is known: row i of X carries its index in X[:, 0]."""

    def __init__(self, F, G):
        self.F, self.G = F, G

    def judge(self, X, exact_failures=True):
        """As ``UHexProblem.judge``: with ``exact_failures=False`` an infeasible member stays
        pending, its G +∞ (its violation would cost the sampled μ check)."""
        i = X[:, 0].astype(int)
        out = {"F": self.F[i], "G": self.G[i], "magnitude": -self.F[i, 0]}
        if not exact_failures:
            failed = self.G[i, 0] > 0
            out.update(G=np.where(failed[:, None], np.inf, self.G[i]), pending=failed)
        return out


def _population(truth, rows, pending):
    """Members ``rows`` of the truth as evaluated with ``defer``: the pending ones with G = +∞."""
    G = np.where(pending[:, None], np.inf, truth.G[rows])
    pop = ArrayPopulation(np.c_[rows, np.zeros(len(rows))], F=truth.F[rows].copy(), G=G,
                          H=np.zeros((len(rows), 0)), magnitude=-truth.F[rows, 0], pending=pending.copy())
    pop.set("CV", violation(G, pop.columns["H"]))
    return pop


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 60), st.integers(0, 60), st.integers(1, 80), st.integers(0, 2**32 - 1))
def test_settle_makes_the_best_k_those_of_full_evaluation(n_known, n_new, k, seed):
    """Parents fully judged, offspring with their sampled-feasible members pending: after settle
    the best k of parents ∪ offspring by Deb's rules are those of full judgement, in order, and
    every member left pending is worse than the k-th best or infeasible (one that failed
    certification once k members were known feasible keeps no violation)."""
    rng = np.random.default_rng(seed)
    n = n_known + n_new
    F = rng.choice(np.linspace(-60, -20, 25), size=(n, 1))      # ties on purpose
    feasible = rng.random(n) < rng.uniform(0.2, 0.95)
    G = np.where(feasible, 0.0, rng.choice([1e-9, 0.5, 3.0], size=n))[:, None]
    sampled_feasible = feasible | (rng.random(n) < 0.5)          # some fail only when certified
    truth = _Truth(F, G)
    known = _population(truth, np.arange(n_known), np.zeros(n_known, bool))
    offspring = np.arange(n_known, n)
    new = _population(truth, offspring, sampled_feasible[offspring])
    settle(truth, new, k, known=known)
    merged = ArrayPopulation.merge(known, new)
    full = ArrayPopulation.merge(known, _population(truth, offspring, np.zeros(n_new, bool)))
    top = deb.order(*deb.f_and_cv(merged))[:k]
    assert np.array_equal(top, deb.order(*deb.f_and_cv(full))[:k])
    assert not merged.columns["pending"][top].any()
    left = pending_rows(new)
    if len(left):
        f, cv = deb.f_and_cv(full)
        kth = f[deb.order(f, cv)[k - 1], 0]
        infeasible = truth.G[offspring[left], 0] > 0
        assert (cv[deb.order(f, cv)[:k], 0] <= 0).all() and ((new.get("F")[left, 0] > kth) | infeasible).all()


def test_settle_certifies_only_what_the_best_k_need():
    """300 feasible parents and 300 offspring, all certifiable: settle certifies just the
    offspring among the best 300 of the 600, not the whole generation."""
    rng = np.random.default_rng(0)
    F = -rng.uniform(20, 60, size=(600, 1))
    truth = _Truth(F, np.zeros((600, 1)))
    known = _population(truth, np.arange(300), np.zeros(300, bool))
    new = _population(truth, np.arange(300, 600), np.ones(300, bool))
    certified = settle(truth, new, 300, known=known)
    needed = int(np.sum(F[300:, 0] <= np.sort(F[:, 0])[299]))
    assert certified == needed < 300


def test_settle_for_the_best_one_certifies_a_batch_at_a_time():
    """BB-BC's crunch (k = 1): the 20 best designs fail certification, so settle certifies two
    batches, best first, and the best member is the 21st."""
    F = -np.linspace(60, 20, 100)[:, None]
    G = np.where(np.arange(100) < 20, 0.5, 0.0)[:, None]
    truth = _Truth(F, G)
    pop = _population(truth, np.arange(100), np.ones(100, bool))
    assert settle(truth, pop, 1) == 2 * BATCH
    assert deb.best_index(*deb.f_and_cv(pop)) == 20


# --- the Pareto survival: NSGA-II's and MO-BBBC's rank and crowding ----------------------------------

class _FrontTruth:
    """As :class:`_Truth` for a pymoo population: G of every member is known, X[:, 0] its index."""

    def __init__(self, G):
        self.G, self.judged = G, 0

    def has_constraints(self):
        return True

    def judge(self, X):
        self.judged += len(X)
        return self.G[X[:, 0].astype(int)]


def _pymoo_population(F, G, pending):
    from pymoo.core.population import Population

    n = len(F)
    shown = np.where(pending[:, None], np.inf, G)
    pop = Population.new("X", np.c_[np.arange(n), np.zeros(n)], "F", F, "G", shown, "pending", pending * 1.0)
    pop.set("CV", violation(shown, np.zeros((n, 0))))
    return pop


@settings(max_examples=150, deadline=None)
@given(st.integers(2, 80), st.integers(1, 60), st.integers(2, 3), st.integers(0, 2**32 - 1))
def test_the_settled_rank_and_crowding_survival_is_that_of_full_evaluation(n, n_survive, n_obj, seed):
    """Members with random objectives on a coarse grid (ties and duplicates on purpose), some
    feasible, some infeasible, the sampled-feasible ones pending: the settled survival keeps
    the very members, in the same order, with the same ranks and crowding, that pymoo's survival
    keeps when every member is judged; and it certifies no more than all of the pending ones."""
    from pymoo.operators.survival.rank_and_crowding import RankAndCrowding

    from uhex.optimisers.deferred import SettledRankAndCrowding

    rng = np.random.default_rng(seed)
    n_survive = min(n_survive, n)
    F = rng.integers(0, 6, size=(n, n_obj)).astype(float)
    feasible = rng.random(n) < rng.uniform(0.2, 0.95)
    G = np.where(feasible, 0.0, rng.choice([1e-9, 0.5, 3.0], size=n))[:, None]
    pending = (feasible | (rng.random(n) < 0.5)) & (rng.random(n) < 0.8)   # some judged already
    truth = _FrontTruth(G)
    settled = SettledRankAndCrowding().do(truth, _pymoo_population(F, G, pending), n_survive=n_survive,
                                          random_state=np.random.default_rng(seed))
    full = RankAndCrowding().do(truth, _pymoo_population(F, G, np.zeros(n, bool)), n_survive=n_survive,
                                random_state=np.random.default_rng(seed))
    for key in ("X", "F", "CV", "rank", "crowding"):
        a, b = (np.asarray(p.get(key), dtype=float) for p in (settled, full))
        assert np.array_equal(a, b, equal_nan=True), key
    assert truth.judged <= int(pending.sum())


@pytest.mark.parametrize("algorithm", ["nsga2", "mobbbc"])
def test_a_deferred_pareto_run_is_the_run_of_full_evaluation(algorithm, monkeypatch):
    """NSGA-II and MO-BBBC under the certified formulation (experiment 2, 60 × 25): the deferred
    run and the run certifying every design give the same front, values, evaluations and
    history, and the deferred one certifies fewer designs."""
    from uhex.model import load_model
    from uhex.optimisers import pareto
    from uhex.problem.multi import MultiObjectiveProblem, formulation_violation

    import uhex.certify

    model = CERTIFIED.apply(load_model())
    certified = {"n": 0}
    certify = uhex.certify.certify

    def counted(designs, *args, **kwargs):
        res = certify(designs, *args, **kwargs)
        certified["n"] += int(res.sampled_feasible.sum())
        return res
    monkeypatch.setattr(uhex.certify, "certify", counted)

    def run():
        r = pareto.run_pareto(algorithm, "experiment2", "magnitude,stroke,size", model, 2, pop_size=60, n_gen=25,
                              violation=formulation_violation(CERTIFIED, model), history=True)
        d = r.to_dict()
        d.pop("wall_time_s")
        d["history"] = [h[1:] for h in d["history"]]
        return d

    deferred, by_deferral = run(), certified["n"]
    monkeypatch.setattr(MultiObjectiveProblem, "can_defer", property(lambda self: False))
    certified["n"] = 0
    assert run() == deferred
    assert 0 < by_deferral < certified["n"]
