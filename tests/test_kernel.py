"""The compiled kernel returns the numpy reference's numbers (uhex.kernel)."""
from __future__ import annotations

import sys

import numpy as np
import pytest

from uhex import backend
from uhex.model import evaluate_numpy, load_model, published_designs

HAVE_NUMBA = "numba" in backend.available_backends()
needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")

#: Experiment-2 bounds (mm), in the order of VARIABLES.
LO = np.array([38, 10, 15, 15, 20, 64, 20, 10, 20], dtype=float)
HI = np.array([60, 30, 51, 51, 56, 100, 50, 17, 50], dtype=float)

FLOAT_FIELDS = ("violation", "magnitude", "tau_mcp", "tau_pip", "c1_range", "c2_range", "stroke")
EXACT_FIELDS = ("feasible", "closed_ok", "sliders_ok", "ratio_ok", "first_failure")
TOL = 1e-9


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def designs():
    """2000 designs inside the experiment-2 bounds, then 500 from a box around them."""
    rng = np.random.default_rng(20240607)
    inside = LO + (HI - LO) * rng.random((2000, 9))
    outside = 0.6 * LO + (1.4 * HI - 0.6 * LO) * rng.random((500, 9))
    return np.vstack([inside, outside])


def assert_same(got, ref):
    """Every field of two Evaluations: floats to 1e-9 (relative, absolute near zero), flags exactly."""
    def close(name, a, b):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        assert a.shape == b.shape, name
        assert np.array_equal(np.isnan(a), np.isnan(b)), f"{name}: NaN in different places"
        ok = np.isnan(b) | (np.abs(a - b) <= TOL * np.maximum(1.0, np.abs(b)))
        worst = np.nanmax(np.abs(a - b) / np.maximum(1.0, np.abs(b)), initial=0.0)
        assert ok.all(), f"{name}: {np.count_nonzero(~ok)} differ, worst {worst:.3g}"

    assert len(got) == len(ref)
    for name in FLOAT_FIELDS:
        close(name, getattr(got, name), getattr(ref, name))
    for name in EXACT_FIELDS:
        a, b = getattr(got, name), getattr(ref, name)
        assert np.array_equal(a, b), f"{name}: {np.count_nonzero(a != b)} differ"
    assert got.violation_parts.keys() == ref.violation_parts.keys()
    for part in ref.violation_parts:
        close(f"violation_parts[{part}]", got.violation_parts[part], ref.violation_parts[part])


def kernel(designs, model):
    return backend.evaluate(designs, model, backend="numba")


@needs_numba
def test_published_designs(model):
    x = published_designs()
    got, ref = kernel(x, model), evaluate_numpy(x, model)
    assert_same(got, ref)
    # Feasibility is the model's business: the shipped slider windows are the tightest that
    # hold both designs, so a rounding-level overrun can make one infeasible on both paths.
    np.testing.assert_allclose(got.magnitude, [31.53, 56.86], atol=1e-6)


@needs_numba
def test_random_designs_inside_and_outside_bounds(model, designs):
    got, ref = kernel(designs, model), evaluate_numpy(designs, model)
    assert_same(got, ref)
    # The sample covers every case the kernel branches on.
    assert ref.feasible.any() and (~ref.closed_ok).any() and (~ref.sliders_ok).any()
    assert (~ref.ratio_ok).any() and np.isnan(ref.magnitude).any()
    assert ((ref.first_failure >= 0) & ~np.isnan(ref.magnitude)).any()


@needs_numba
@pytest.mark.parametrize("changes", [
    {"sweep_mode": "path"},
    {"sweep_step_deg": 5.0},
    {"sweep_mode": "path", "sweep_step_deg": 5.0},
    {"Lp": 40.0, "Lm": 22.0},
    {"Lp": 52.0, "Lm": 30.0, "sweep_step_deg": 7.5},
    {"sigma": (1, -1, 1, 1)},
    {"torque_ratio": (0.2, 5.0), "c1_limits": (2.0, 15.0)},
], ids=lambda c: ",".join(f"{k}={v}" for k, v in c.items()))
def test_other_sweeps_and_fingers(model, designs, changes):
    m = model.replace(**changes)
    x = np.vstack([published_designs(), designs[::5]])
    assert_same(kernel(x, m), evaluate_numpy(x, m))


@needs_numba
def test_single_design_and_empty_batch(model):
    x = published_designs()[1]
    assert_same(kernel(x, model), evaluate_numpy(x, model))
    assert len(kernel(np.empty((0, 9)), model)) == 0
    with pytest.raises(ValueError, match="shape"):
        kernel(np.ones((3, 8)), model)


@needs_numba
def test_bit_identical_with_1_and_2_threads(model, designs):
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 threads")
    before = backend.get_threads()
    try:
        backend.set_threads(1)
        one = kernel(designs, model)
        backend.set_threads(2)
        two = kernel(designs, model)
    finally:
        backend.set_threads(before)
    for name in FLOAT_FIELDS + EXACT_FIELDS:
        assert np.array_equal(getattr(one, name), getattr(two, name), equal_nan=True), name
    for part in one.violation_parts:
        assert np.array_equal(one.violation_parts[part], two.violation_parts[part]), part


def _libm_trigonometry() -> bool:
    """Whether numpy's float64 sin, cos and arctan2 are the C library's here (as numba's are)."""
    import math

    x = np.random.default_rng(1).uniform(-7.0, 7.0, 4001)
    y = np.random.default_rng(2).uniform(-7.0, 7.0, 4001)
    return (np.array_equal(np.sin(x), [math.sin(v) for v in x]) and np.array_equal(np.cos(x), [math.cos(v) for v in x])
            and np.array_equal(np.arctan2(y, x), [math.atan2(a, b) for a, b in zip(y, x)]))


@needs_numba
@pytest.mark.parametrize("lengths", [False, True])
def test_compiled_linkage_points_are_the_numpy_constructions(model, designs, lengths, monkeypatch):
    """Every point and the closure flag of the compiled construction against
    :func:`uhex.model.linkage.construct` (positions only), at the sweep's poses and at random ones
    beyond it (many that do not close), on the model's finger or per-design phalanx lengths: the
    same bits where numpy's trigonometry is the C library's, within 1e-12 everywhere."""
    from uhex.model.linkage import construct
    from uhex.model.sweep import sweep_poses

    rng = np.random.default_rng(7)
    poses = np.vstack([sweep_poses(model), rng.uniform(-0.6, 2.2, (25, 2))])
    per_design = (rng.uniform(30.0, 60.0, len(designs)), rng.uniform(18.0, 40.0, len(designs))) if lengths else None
    monkeypatch.setenv(backend.ENV_VAR, "numba")
    points, closed = backend.linkage_points(designs, poses, model, per_design)
    link = construct(designs, poses, model, lengths=per_design, derivatives=False)
    assert np.array_equal(closed, link.closed) and 0.3 < closed.mean() < 0.95
    assert points.keys() == link.points.keys()
    exact = _libm_trigonometry()
    for name, ref in link.points.items():
        ref = ref.value()
        assert points[name].shape == ref.shape
        assert np.allclose(points[name], ref, rtol=1e-12, atol=1e-12, equal_nan=True), name
        if exact:
            assert np.array_equal(points[name], ref, equal_nan=True), name
    empty, none_closed = backend.linkage_points(np.empty((0, 9)), poses, model)
    assert none_closed.shape == (0, len(poses)) and empty["A"].shape == (0, len(poses), 2)
    first = per_design and tuple(x[:50] for x in per_design)
    asked, _ = backend.linkage_points(designs[:50], poses, model, first, backend="numpy")   # the reference, asked for
    assert all(np.array_equal(asked[k], v.value()[:50], equal_nan=True) for k, v in link.points.items())
    monkeypatch.setenv(backend.ENV_VAR, "numpy")   # the numpy path of the same entry point: construct's own
    ref_points, ref_closed = backend.linkage_points(designs[:50], poses, model, first)
    assert np.array_equal(ref_closed, link.closed[:50])
    assert all(np.array_equal(ref_points[k], v.value()[:50], equal_nan=True) for k, v in link.points.items())


@needs_numba
def test_backend_selection(model, monkeypatch):
    assert backend.available_backends() == ("numpy", "numba")
    monkeypatch.delenv(backend.ENV_VAR, raising=False)
    assert backend.resolve_backend("auto") == "numba"
    monkeypatch.setenv(backend.ENV_VAR, "numpy")
    assert backend.resolve_backend("auto") == "numpy"
    assert backend.resolve_backend("numba") == "numba"  # an explicit choice beats the variable
    monkeypatch.setenv(backend.ENV_VAR, "fortran")
    with pytest.raises(backend.BackendError, match="UHEX_BACKEND"):
        backend.resolve_backend("auto")
    with pytest.raises(backend.BackendError, match="unknown backend"):
        backend.resolve_backend("cuda")


@needs_numba
def test_clearance_runs_on_numpy(model):
    x = published_designs()
    got = backend.evaluate(x, model, backend="numba", with_clearance=True)
    ref = evaluate_numpy(x, model, with_clearance=True)
    assert got.penetration is not None
    np.testing.assert_array_equal(got.penetration, ref.penetration)


def test_fallback_without_numba(model, monkeypatch):
    import uhex.kernel

    # numba "not installed": its import fails, and the kernel module has to be imported anew.
    monkeypatch.setitem(sys.modules, "numba", None)
    monkeypatch.setitem(sys.modules, "uhex.kernel.numba_kernel", None)
    monkeypatch.delattr(uhex.kernel, "numba_kernel", raising=False)
    monkeypatch.setattr(backend, "_kernel", None)
    monkeypatch.setattr(backend, "_kernel_error", None)
    monkeypatch.delenv(backend.ENV_VAR, raising=False)
    assert backend.available_backends() == ("numpy",)
    assert backend.resolve_backend("auto") == "numpy"
    assert backend.get_threads() == 1
    x = published_designs()
    got = backend.evaluate(x, model)
    assert_same(got, evaluate_numpy(x, model))
    with pytest.raises(backend.BackendError, match="not available"):
        backend.evaluate(x, model, backend="numba")
