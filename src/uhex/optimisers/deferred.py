"""Deferred certification: certify only the designs whose verdict the algorithm reads.

Under a certified formulation, judging a design that passes the sampled check costs about as
much as a hundred sampled checks (its cells, :mod:`uhex.certify`); the others are judged by
the sampled check alone.  The paper's two algorithms read few of those verdicts:

* the GA reads its offspring only through μ+λ survival, which keeps the best μ of
  parents ∪ offspring by Deb's rules (and the best-so-far record, which reads the best);
* BB-BC's best-fit crunch reads only the best member of the generation.

So their evaluator (:class:`~.population.BatchEvaluator` with ``defer=True``) leaves the
sampled-feasible designs *pending*: their objective is already exact (|τ| at the closed pose
is sampled either way), their violation +∞ until certified.  :func:`settle` then certifies
pending members, best objective first, until the best ``k`` of ``known`` ∪ ``pop`` by Deb's
rules are certain:

    repeat:
        f* ← the k-th best objective of the feasible members ∪ the pending ones (+∞ if fewer than k)
        certify the pending members with objective ≤ f*, best first (at least BATCH of them
                                                           while fewer than k are known feasible)
    until no pending member has objective ≤ f*

A pending member with objective ≤ f* is among the best k even if every pending member were
feasible, so it must be certified whatever the others' certificates; one certified beyond those
is extra work, never a different result.  Once k members are known feasible, a member that then
fails certification cannot be among the best k either (it ranks behind every feasible one), so
its violation is not needed: it stays pending, known infeasible, and the sampled μ check that
would grade it (``certify(exact_failures=False)``, a few ms per call) is left out.  At the end
f* is the k-th best feasible objective, and a member still pending cannot be among the best k
whatever its certificate: if feasible it ranks behind k feasible members with a strictly better
objective, if not behind every feasible one.  Nor can it improve the best-so-far record (its
objective is worse than f*).  So survival, the crunch, the record and every later generation are
those of full evaluation, bit for bit; ``tests/test_deferred.py`` holds runs to that.  A design
left pending is never certified (the GA discards it; BB-BC certifies its last population at the
end, so the result's population is fully judged).

NSGA-II's and MO-BBBC's rank-and-crowding survival reads the members of its first fronts, so
:func:`settle_fronts` certifies the pending members of those fronts until none of them is
pending (:class:`SettledRankAndCrowding`; docs/pareto.md).
"""
from __future__ import annotations

import numpy as np
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding

from .population import ArrayPopulation, violation

#: Pending members certified per call at least (best objective first) while fewer than k members
#: are known feasible (BB-BC's k = 1): the best sampled-feasible designs often fail certification,
#: and each call costs a few ms of its own.  With k feasible known only the needed ones are certified.
BATCH = 16


def pending_rows(pop) -> np.ndarray:
    """Indices of the members of ``pop`` whose verdict waits (none for a fully judged population)."""
    if not isinstance(pop, ArrayPopulation) or "pending" not in pop.columns:
        return np.zeros(0, np.int64)
    return np.flatnonzero(pop.columns["pending"])


def settle(problem, pop, k: int, known=None) -> int:
    """Certify pending members of ``pop`` until the best ``k`` of ``known`` ∪ ``pop`` are certain
    (see the module docstring); ``known``: a fully judged population (the GA's parents).
    Writes the certified members' F, G, CV and magnitude in place; returns how many it certified."""
    waiting = pending_rows(pop)
    if not len(waiting):
        return 0
    F = pop.columns["F"][:, 0]
    waiting = waiting[np.argsort(F[waiting], kind="stable")]
    feasible_f = [F[(pop.columns["CV"][:, 0] <= 0) & ~pop.columns["pending"]]]
    if known is not None and len(known):
        f, cv = known.get("F", "CV")
        feasible_f.append(f[cv[:, 0] <= 0, 0])
    feasible_f = np.concatenate(feasible_f)
    done = 0
    while done < len(waiting):
        rest = waiting[done:]                      # pending, best objective first
        f_star = _kth_best(np.concatenate([feasible_f, F[rest]]), k)
        needed = int(np.searchsorted(F[rest], f_star, side="right"))
        if needed == 0:
            break
        enough = len(feasible_f) >= k
        rows = rest[:needed if enough else max(needed, BATCH)]
        _certify(problem, pop, rows, exact_failures=not enough)
        feasible_f = np.concatenate([feasible_f, F[rows][pop.columns["CV"][rows, 0] <= 0]])
        done += len(rows)
    return done


def settle_all(problem, pop) -> int:
    """Certify every pending member of ``pop``; returns how many."""
    rows = pending_rows(pop)
    if len(rows):
        _certify(problem, pop, rows)
    return len(rows)


def _kth_best(f: np.ndarray, k: int) -> float:
    """The k-th smallest of ``f`` (+∞ if it has fewer than k)."""
    return float(np.partition(f, k - 1)[k - 1]) if len(f) >= k else np.inf


def _certify(problem, pop, rows, exact_failures: bool = True) -> None:
    """Judge members ``rows``; with ``exact_failures=False`` those that fail certification may
    stay pending (CV +∞), when their violation would cost the sampled μ check to know."""
    out = problem.judge(pop.columns["X"][rows], exact_failures=exact_failures)
    for key in ("F", "G", "magnitude"):
        pop.columns[key][rows] = out[key]
    H = pop.columns.get("H", np.zeros((len(pop), 0)))[rows]
    pop.columns["CV"][rows] = violation(out["G"], H)
    pop.columns["pending"][rows] = out.get("pending", False)


# --- the same for a Pareto survival: NSGA-II's and MO-BBBC's rank and crowding ----------------------

def settle_fronts(problem, pop, n_survive: int) -> int:
    """Certify pending members of the pymoo population ``pop`` until its best ``n_survive`` by
    non-dominated rank are certain (NSGA-II's survival, Deb et al. 2002); returns how many.

        repeat:
            fronts ← the non-dominated fronts of the feasible members ∪ the pending ones, up to
                     the first at which n_survive are ranked (all, if there are fewer)
            certify the pending members of those fronts
        until none of them is pending

    A design's front is set by the designs that dominate it, which sit in earlier fronts; so
    once no member of those fronts is pending, they are the fronts of full evaluation, member
    for member and in the same order: a pending design dominates none of their members, and an
    infeasible one is not ranked.  The crowding distances within a front are those of its
    members.  So survival is that of full evaluation; the members still pending (CV = +∞) rank
    behind at least n_survive feasible members, as infeasible ones, whatever their certificates.
    With fewer than n_survive members feasible or pending, every verdict is read: all are certified.
    """
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    pending = np.array([ind.data.get("pending", 0.0) > 0 for ind in pop], dtype=bool)
    if not pending.any():
        return 0
    # (read off the individuals: pymoo's Population.get costs ~25 µs a member here)
    F = np.array([ind.F for ind in pop])
    feasible = np.array([ind.CV[0] <= 0 for ind in pop]) & ~pending
    done = 0
    while pending.any():
        ranked = np.flatnonzero(feasible | pending)
        if len(ranked) < n_survive:
            rows = np.flatnonzero(pending)
        else:
            fronts, n = [], 0
            for front in NonDominatedSorting().do(F[ranked], n_stop_if_ranked=n_survive):
                fronts.append(front)
                n += len(front)
                if n >= n_survive:
                    break
            members = ranked[np.concatenate(fronts)]
            rows = members[pending[members]]
            if not len(rows):
                break
        judged = pop[rows]
        G = problem.judge(np.array([ind.X for ind in judged]))
        cv = violation(G, np.zeros((len(rows), 0)))
        judged.set("G", G, "CV", cv, "pending", np.zeros(len(rows)))
        pending[rows], feasible[rows] = False, cv[:, 0] <= 0
        done += len(rows)
    return done


class SettledRankAndCrowding(RankAndCrowding):
    """pymoo's rank-and-crowding survival, after :func:`settle_fronts` has certified what it reads."""

    def do(self, problem, pop, *args, n_survive=None, **kwargs):
        settle_fronts(problem, pop, len(pop) if n_survive is None else n_survive)
        return super().do(problem, pop, *args, n_survive=n_survive, **kwargs)
