"""A population held as arrays, and the evaluator that judges it in one batch per generation.

pymoo's :class:`~pymoo.core.population.Population` is an array of ``Individual`` objects:
every population built, read (``get``) or written (``set``) goes through one Python object
per design.  The paper's GA and BB-BC handle 300 designs 51 times a run, and that bookkeeping
cost them four times the evaluation itself.  :class:`ArrayPopulation` keeps the same data as
one array per attribute (row i is individual i) behind the part of pymoo's interface those
algorithms and pymoo's own loop use (``len``, indexing, ``get``, ``set``, ``merge``);
:class:`BatchEvaluator` is pymoo's :class:`~pymoo.core.evaluator.Evaluator` for it.

The values are pymoo's, bit for bit: ``F`` and ``G`` are what the problem returns and the
violation is pymoo's ``CV = Σ max(0, G) + Σ max(0, |H| − 10⁻⁴)`` (no equality constraints
here, so the second sum is 0), computed once per generation for the whole batch.
"""
from __future__ import annotations

import numpy as np
from pymoo.core.evaluator import Evaluator
from pymoo.core.individual import Individual
from pymoo.core.population import Population

#: The attributes evaluation gives a population (pymoo's default ``Evaluator.evaluate_values_of``).
EVALUATED = ("F", "G", "H")


class Member:
    """Row i of an :class:`ArrayPopulation`, read like a pymoo ``Individual`` (``X``, ``F``, ``CV``, ``f``, ``cv``)."""

    __slots__ = ("_pop", "_i")

    def __init__(self, pop: "ArrayPopulation", i: int):
        self._pop, self._i = pop, i

    def __getattr__(self, key):
        try:
            return self._pop.get(key)[self._i]
        except KeyError as exc:
            raise AttributeError(*exc.args) from None


class ArrayPopulation:
    """A population as arrays, one per attribute: ``X`` (n, n_var) and, once evaluated, ``F``, ``G``, ``H``, ``CV``.

    ``pop[i]`` is a :class:`Member`; ``pop[indices]`` (an integer or boolean array, a slice)
    is a new population of those rows.  ``get`` also derives pymoo's ``FEAS`` (CV ≤ 0) and
    the first-column shorthands ``f``, ``cv``, ``feas``.
    """

    __slots__ = ("columns",)

    def __init__(self, X=None, **columns):
        self.columns = {"X": np.asarray(X, dtype=float)} if X is not None else {}
        self.columns.update(columns)

    @classmethod
    def new(cls, *args, **kwargs) -> "ArrayPopulation":
        """``ArrayPopulation.new("X", X, "F", F)``, as pymoo's ``Population.new``."""
        return cls(**dict(zip(args[::2], args[1::2])), **kwargs)

    @classmethod
    def merge(cls, a: "ArrayPopulation", b: "ArrayPopulation") -> "ArrayPopulation":
        """``a`` then ``b`` (the attributes both have)."""
        return cls(**{k: np.concatenate([v, b.columns[k]]) for k, v in a.columns.items() if k in b.columns})

    def __len__(self) -> int:
        return len(self.columns["X"])

    def __getitem__(self, index):
        if isinstance(index, (int, np.integer)):
            return Member(self, int(index))
        return ArrayPopulation(**{k: v[index] for k, v in self.columns.items()})

    def __setitem__(self, index, member: Member) -> None:
        """Row ``index`` becomes a copy of ``member`` (a row of a population with the same attributes)."""
        for k, v in self.columns.items():
            v[index] = member._pop.columns[k][member._i]

    @property
    def evaluated(self) -> bool:
        return "F" in self.columns

    def get(self, *keys):
        """The attributes named (one array, or a tuple for several), as pymoo's ``Population.get``."""
        values = tuple(self._get(k) for k in keys)
        return values[0] if len(keys) == 1 else values

    def _get(self, key):
        if key in self.columns:
            return self.columns[key]
        if key == "FEAS":
            return self.columns["CV"] <= Individual.default_config()["cv_eps"]
        if key in ("f", "cv", "feas"):
            return self._get(key.upper())[:, 0]
        raise KeyError(f"the population has no attribute {key!r} (it has {', '.join(self.columns)})")

    def set(self, key, values) -> "ArrayPopulation":
        """Attribute ``key`` of every row: an array with one row per individual, or one value for all."""
        values = np.asarray(values)
        self.columns[key] = values if values.ndim and len(values) == len(self) else np.full(len(self), values)
        return self

    def to_population(self) -> Population:
        """The same individuals as a pymoo ``Population`` (for code that needs ``Individual`` objects)."""
        pop = Population.new(*[x for k, v in self.columns.items() if k != "CV" for x in (k, v)])
        if "CV" in self.columns:
            pop.set("CV", self.columns["CV"])
        for ind in pop:
            ind.evaluated = {k for k in EVALUATED if k in self.columns}
        return pop


def violation(G: np.ndarray, H: np.ndarray) -> np.ndarray:
    """pymoo's ``CV`` of every row, (n, 1): Σ max(0, G) + Σ max(0, |H| − 10⁻⁴) (pymoo's default config)."""
    config = Individual.default_config()
    ieq, eq = config["cv_ieq"], config["cv_eq"]
    if ieq["scale"] is not None or ieq["pow"] is not None or eq["scale"] is not None or eq["pow"] is not None:
        raise NotImplementedError("pymoo's violation settings changed: scale and pow are not applied here")
    cv = np.maximum(0.0, G - ieq["eps"]).sum(axis=1) if G.shape[1] else np.zeros(len(G))
    cv = cv + (np.maximum(0.0, np.abs(H) - eq["eps"]).sum(axis=1) if H.shape[1] else 0.0)
    return cv[:, None]


class BatchEvaluator(Evaluator):
    """pymoo's evaluator, judging an :class:`ArrayPopulation` in one call of the problem.

    ``defer=True`` (the paper's GA and BB-BC, which certify what they read:
    :mod:`uhex.optimisers.deferred`) asks the problem to leave the certification of designs
    that pass the sampled check for later; their rows are then ``pending`` (a boolean column)
    with CV = +∞.  A problem that cannot defer judges every design, as without it.
    A pymoo ``Population`` is handed to pymoo's own evaluator unchanged.
    """

    def __init__(self, *args, defer: bool = False, **kwargs):
        super().__init__(*args, **kwargs)
        self.defer = bool(defer)

    def eval(self, problem, pop, skip_already_evaluated=None, evaluate_values_of=None, count_evals=True, **kwargs):
        if not isinstance(pop, ArrayPopulation):
            return super().eval(problem, pop, skip_already_evaluated=skip_already_evaluated,
                                evaluate_values_of=evaluate_values_of, count_evals=count_evals, **kwargs)
        skip = self.skip_already_evaluated if skip_already_evaluated is None else skip_already_evaluated
        values = list(self.evaluate_values_of if evaluate_values_of is None else evaluate_values_of)
        todo = len(pop) > 0 and not (skip and pop.evaluated)
        if todo:
            if self.defer:
                kwargs["defer"] = True
            out = problem.evaluate(pop.columns["X"], return_values_of=values, return_as_dictionary=True, **kwargs)
            if "pending" in out:   # (pymoo hands every output back as floats)
                out["pending"] = np.asarray(out["pending"]) > 0
            pop.columns.update({k: v for k, v in out.items() if v is not None})
            empty = np.zeros((len(pop), 0))
            pop.columns["CV"] = violation(out.get("G", empty), out.get("H", empty))
        if count_evals and todo:
            self.n_eval += len(pop)
        if self.callback:
            self.callback(pop)
        return pop
