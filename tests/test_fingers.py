"""Finger populations: each finger's results are a single-finger evaluation; the robust verdict; bad files."""
import numpy as np
import pytest

from uhex.backend import available_backends, evaluate, evaluate_fingers
from uhex.certify import certify
from uhex.model import load_model, published_designs
from uhex.model.fingers import Aggregate, FingerError, load_population, parse_aggregate, single_finger
from uhex.problem.formulation import load_formulation
from uhex.problem.spaces import get_space

from certified_designs import DEAD_POINT_DESIGNS
from fingers_data import ROBUST

FIELDS = ("violation", "magnitude", "tau_mcp", "tau_pip", "stroke", "c1_range", "c2_range")


def designs(n=300, seed=3):
    """The published designs and random ones in the experiment-2 box (some feasible on some fingers)."""
    space = get_space("experiment2")
    lo, hi = np.asarray(space.lower), np.asarray(space.upper)
    random = lo + (hi - lo) * np.random.default_rng(seed).random((n, space.n_var))
    return np.vstack([published_designs(), ROBUST, space.full(random)])


def close(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert np.array_equal(np.isnan(a), np.isnan(b))
    ok = ~np.isnan(a)
    np.testing.assert_allclose(a[ok], b[ok], rtol=1e-12, atol=0)


@pytest.mark.parametrize("backend", available_backends())
def test_each_finger_equals_a_single_finger_evaluation(backend):
    model, pop, x = load_model(), load_population(), designs()
    ev = evaluate_fingers(x, pop.Lp, pop.Lm, model, backend=backend)
    assert ev.feasible.shape == (len(x), len(pop))
    for f in range(len(pop)):
        alone = evaluate(x, pop.model_for(model, f), backend=backend)
        mine = ev.finger(f)
        for name in FIELDS:
            close(getattr(mine, name), getattr(alone, name))
        for name in ("feasible", "first_failure", "closed_ok", "sliders_ok", "ratio_ok"):
            assert np.array_equal(getattr(mine, name), getattr(alone, name))
    # the fingers differ (Lp enters the linkage), so the test would see a finger mix-up
    assert not np.allclose(ev.magnitude[:, 0], ev.magnitude[:, 3], equal_nan=True)


def test_kernel_and_reference_agree_on_the_population():
    if "numba" not in available_backends():
        pytest.skip("numba not available")
    model, pop, x = load_model(), load_population(), designs(100)
    a = evaluate_fingers(x, pop.Lp, pop.Lm, model, backend="numba")
    b = evaluate_fingers(x, pop.Lp, pop.Lm, model, backend="numpy")
    assert np.array_equal(a.feasible, b.feasible)
    np.testing.assert_allclose(a.violation, b.violation, rtol=1e-9, atol=1e-9)


def test_the_kernel_evaluates_each_distinct_proximal_length_once(monkeypatch):
    """Without clearance the kernel sees a finger through Lp alone: on the default population
    (7 fingers, 5 distinct Lp) it runs the 5, and every finger's rows are, bit for bit, those of
    running the kernel on all 7 Lp."""
    if "numba" not in available_backends():
        pytest.skip("numba not available")
    from uhex import backend
    from uhex.kernel import numba_kernel

    model, pop, x = load_model(), load_population(), designs(200)
    assert len(np.unique(pop.Lp)) < len(pop) and not model.clearance.as_constraint
    every = backend.kernel_evaluation(numba_kernel.run_fingers(x, backend.sweep_poses(model), model, pop.Lp))
    every = every.per_finger(len(pop))
    ran = []
    run_fingers = numba_kernel.run_fingers
    monkeypatch.setattr(numba_kernel, "run_fingers", lambda d, p, m, lp: ran.append(list(lp)) or run_fingers(d, p, m, lp))
    ev = evaluate_fingers(x, pop.Lp, pop.Lm, model, backend="numba")
    assert ran == [sorted(set(pop.Lp.tolist()))]
    for name, value in vars(every).items():
        if isinstance(value, np.ndarray):
            assert np.array_equal(getattr(ev, name), value, equal_nan=value.dtype.kind == "f"), name
    for name, value in every.violation_parts.items():
        assert np.array_equal(ev.violation_parts[name], value, equal_nan=True), name


def test_population_verdict_is_every_finger_and_the_worst_magnitude():
    model, pop, x = load_model(), load_population(), designs()
    v = load_formulation("paper").with_population(pop).evaluate(x, model)
    per = v.detail
    assert np.array_equal(v.feasible, per.feasible.all(axis=1))
    np.testing.assert_array_equal(v.violation, per.violation.sum(axis=1))
    close(v.magnitude, per.magnitude.min(axis=1))
    assert v.feasible.any() and (~v.feasible & per.feasible.any(axis=1)).any()  # both kinds occur
    assert np.array_equal(v.feasible, v.violation == 0)


@pytest.mark.parametrize("formulation", ["paper", "certified"])
def test_population_of_one_reproduces_the_single_finger_results(formulation):
    model = load_model()
    x = designs(20) if formulation == "paper" else published_designs()
    form = load_formulation(formulation)
    one = form.with_population(single_finger(model)).evaluate(x, model)
    alone = form.evaluate(x, model)
    assert np.array_equal(one.feasible, alone.feasible)
    assert np.array_equal(one.violation, alone.violation)
    assert np.array_equal(one.magnitude, alone.magnitude, equal_nan=True)


def test_certified_per_finger_equals_certifying_that_finger():
    model = load_model()
    pop = load_population().with_aggregate("mean")
    x = np.vstack([published_designs(), ROBUST])
    form = load_formulation("certified")
    v = form.with_population(pop).evaluate(x, model)
    assert v.feasible.tolist() == [False, False, True, True]
    applied = form.apply(model)
    for f in range(len(pop)):
        alone = certify(x, pop.model_for(applied, f), form.options())
        assert np.array_equal(v.detail.feasible[:, f], alone.certified)
        close(v.detail.violation[:, f], alone.violation)
        close(v.detail.magnitude[:, f], alone.magnitude)
    close(v.magnitude, v.detail.magnitude @ (pop.weights / pop.weights.sum()))


def test_certified_population_verdict_is_the_sampled_one_where_a_finger_fails_a_sample(monkeypatch):
    """A design failing a sampled pose of some finger keeps its sampled verdict (the sum of its
    fingers' sampled violations); the others sum their fingers' certificates.  The optimisers'
    call (``per_finger=False``) gives the same verdict, certifying only the designs that pass
    the sampled check on every finger."""
    import uhex.certify as certify_module

    model, pop = load_model(), load_population()
    x = np.vstack([published_designs(), ROBUST, DEAD_POINT_DESIGNS, designs(120, seed=5)[4:]])
    form = load_formulation("certified")
    applied = form.apply(model)
    full = form.with_population(pop).evaluate(x, model)
    sampled = np.stack([evaluate(x, pop.model_for(applied, f)).violation for f in range(len(pop))], axis=1)
    certified = np.stack([certify(x, pop.model_for(applied, f), form.options()).violation
                          for f in range(len(pop))], axis=1)
    everywhere = (sampled == 0).all(axis=1)
    somewhere = (sampled == 0).any(axis=1) & ~everywhere
    assert everywhere.sum() >= 2 and somewhere.sum() >= 2
    # where a design passes the sampled check of some fingers only, its certificates there add to
    # the violation: the test sees it if the sampled verdict is not the one kept
    assert (certified[somewhere] > sampled[somewhere]).any()
    close(full.violation[~everywhere], sampled[~everywhere].sum(axis=1))
    close(full.violation[everywhere], certified[everywhere].sum(axis=1))

    asked = []
    original = certify_module.certify

    def spy(designs, *args, **kwargs):
        asked.append(np.array(designs))
        return original(designs, *args, **kwargs)

    monkeypatch.setattr(certify_module, "certify", spy)
    fast = form.with_population(pop).evaluate(x, model, per_finger=False)
    assert len(asked) == 1 and np.array_equal(asked[0], x[everywhere])
    assert fast.detail is None
    assert np.array_equal(fast.feasible, full.feasible)
    assert np.array_equal(fast.violation, full.violation)
    assert np.array_equal(fast.magnitude, full.magnitude, equal_nan=True)


def test_aggregates():
    m = np.array([[3.0, 1.0, 2.0, 4.0], [1.0, np.nan, 2.0, 3.0]])
    w = np.array([1.0, 1.0, 1.0, 1.0])
    close(Aggregate("worst")(m, w), [1.0, np.nan])
    close(Aggregate("mean")(m, w), [2.5, np.nan])
    close(parse_aggregate("p50")(m, w), [2.0, np.nan])   # the smallest |τ| with half the weight at or below
    close(parse_aggregate("p0")(m, w), [1.0, np.nan])    # p0 is the worst finger
    close(parse_aggregate("p100")(m, w), [4.0, np.nan])
    close(parse_aggregate("p50")(m, np.array([1.0, 1.0, 1.0, 5.0])), [4.0, np.nan])  # weighted
    for bad in ("p101", "best", "p-1", "50"):
        with pytest.raises(FingerError):
            parse_aggregate(bad)


def test_default_population_follows_its_stated_derivation():
    pop = load_population()
    src = pop.source
    z, cv, means = src["z"], src["cv"], src["means_mm"]
    by_name = {f.name: f for f in pop.fingers}
    for name, sex, sign in (("women p5", "women", -1), ("men p95", "men", +1)):
        for key in ("Lp", "Lm"):
            assert getattr(by_name[name], key) == round(means[sex][key] * (1 + sign * z * cv), 1)
    lo, hi = by_name["women p5"], by_name["men p95"]
    corners = {(f.Lp, f.Lm) for f in pop.fingers}
    assert {(lo.Lp, lo.Lm), (lo.Lp, hi.Lm), (hi.Lp, lo.Lm), (hi.Lp, hi.Lm)} <= corners
    model = load_model()
    assert (model.Lp, model.Lm) in corners
    assert src["reference"] and pop.aggregate == Aggregate("worst")


BAD_FILES = {
    "not toml": ("[[finger]\nLp = 40", "not valid TOML"),
    "no fingers": ("[population]\nname = 'x'\n", "no fingers"),
    "short Lp": ("[[finger]]\nLp = 2\nLm = 20\n", "finger 1.Lp must be a length"),
    "Lm missing": ("[[finger]]\nLp = 40\n", "finger 1.Lm must be a length"),
    "Lp text": ("[[finger]]\nLp = 'long'\nLm = 20\n", "finger 1.Lp must be a length"),
    "weight": ("[[finger]]\nLp = 40\nLm = 20\nweight = 0\n", "weight must be a positive number"),
    "unknown key": ("[[finger]]\nLp = 40\nLm = 20\nLd = 3\n", "unknown key(s) Ld"),
    "unknown table": ("[hand]\nK = 1\n[[finger]]\nLp = 40\nLm = 20\n", "unknown table(s) hand"),
    "twice": ("[[finger]]\nname = 'a'\nLp = 40\nLm = 20\n[[finger]]\nname = 'a'\nLp = 41\nLm = 20\n",
              "given more than once"),
    "aggregate": ("[population]\naggregate = 'median'\n[[finger]]\nLp = 40\nLm = 20\n", "aggregate must be"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_population_files_give_one_line_errors(tmp_path, case):
    text, message = BAD_FILES[case]
    path = tmp_path / "fingers.toml"
    path.write_text(text)
    with pytest.raises(FingerError) as info:
        load_population(path)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_missing_file():
    with pytest.raises(FingerError, match="cannot read finger population"):
        load_population("/no/such/fingers.toml")


def test_record_names_the_hands():
    pop = load_population()
    rec = load_formulation("certified").with_population(pop).as_dict()["population"]
    assert rec["name"] == pop.name and rec["origin"] == "default" and len(rec["sha256"]) == 64
    assert len(rec["fingers"]) == len(pop) and rec["aggregate"] == "worst"
    assert pop.with_aggregate("mean").digest() != pop.digest()


@pytest.mark.parametrize("backend", available_backends())
def test_certifying_the_pairs_together_equals_certifying_each_finger(backend, monkeypatch):
    """certify(fingers=…) puts every (design, finger) pair in the same passes, with its own Lp in
    the enclosures; each finger's rows equal certifying on a model holding that finger, field by field."""
    monkeypatch.setenv("UHEX_BACKEND", backend)
    model = load_model()
    pop = load_population()
    form = load_formulation("certified")
    applied = form.apply(model)
    jitter = np.random.default_rng(5).normal(0.0, 0.6, (12, 9))
    x = np.vstack([published_designs(), ROBUST, published_designs()[1] + jitter, designs(60)[-60:]])
    together = certify(x, applied, form.options(), fingers=(pop.Lp, pop.Lm))
    assert len(together.certified) == len(x) * len(pop)
    outcomes = set()
    for f in range(len(pop)):
        alone = certify(x, pop.model_for(applied, f), form.options())
        got = together.finger(f, len(pop))
        for name, want in vars(alone).items():
            have = getattr(got, name)
            if want.dtype == object:
                assert have.tolist() == want.tolist(), name
            else:
                assert np.array_equal(have, want, equal_nan=True), name
        outcomes |= set(zip(alone.certified.tolist(), alone.sampled_feasible.tolist()))
    # The set holds certified pairs, pairs failing only between samples, and sampled failures.
    assert {(True, True), (False, False)} <= outcomes
