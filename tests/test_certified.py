"""The certified check (issue 9): enclosures, soundness on dense grids, artefacts, published designs."""
from __future__ import annotations

import numpy as np
import pytest

from certified_designs import ARTEFACT_1154, DEAD_POINT_DESIGNS, EARLIER_MODEL, candidates
from uhex import evaluate
from uhex.certify import Options, certify
from uhex.certify.cells import domain_cells, split
from uhex.certify.check import FIRST_CELL_DEG
from uhex.certify.enclosure import enclose
from uhex.certify.transmission import transmission_angles
from uhex.certify.windows import continuous_windows
from uhex.model import assess, construct, design_vector, load_model, published_designs, sweep_poses
from uhex.optimisers.runner import run_optimizer
from uhex.problem.formulation import load_formulation

MODEL = load_model()
BOTH = (Options(), Options(ratio_on="direction"))
#: Cells of the first cover of the shipped pose domain.
FIRST_CELL_CELLS = len(domain_cells(MODEL, FIRST_CELL_DEG))


def _sampled_feasible(n, seed):
    rng = np.random.default_rng(seed)
    lo = np.array([38, 10, 15, 15, 20, 64, 20, 10, 20.0])
    hi = np.array([60, 30, 51, 51, 56, 100, 50, 17, 50.0])
    x = lo + (hi - lo) * rng.random((40 * n, 9))
    return x[evaluate(x, MODEL).feasible][:n]


def _inside(lo, hi, x, scale):
    ok = np.isnan(lo) | np.isnan(hi) | ((lo <= x + 1e-12 * scale) & (x - 1e-12 * scale <= hi))
    return ok | np.isnan(x)


@pytest.mark.parametrize("size", [10.0, 1.0, 0.05])
def test_enclosures_contain_the_construction_at_poses_inside_the_cell(size):
    rng = np.random.default_rng(int(size * 100))
    designs = np.vstack([_sampled_feasible(20, 1), published_designs()])
    n_cells, n_poses = 30, 8
    for d in designs:
        a = rng.uniform(0, 80 - size, n_cells)
        c = rng.uniform(0, 90 - size, n_cells)
        cells = np.stack([a, a + size, c, c + size], axis=1)
        enc = enclose(np.repeat(d[None], n_cells, 0), cells, MODEL)
        for j in range(n_poses):
            t = rng.random((n_cells, 2))
            poses = np.radians(np.stack([a + t[:, 0] * size, c + t[:, 1] * size], axis=1))
            link = construct(d[None], poses, MODEL)
            closed = link.closed[0]
            mu = transmission_angles(d[None], poses, MODEL)
            checks = {"c1": link.c1.v[0], "c2": link.c2.v[0], "l_OA": link.l_OA.v[0]}
            for name, x in checks.items():
                lo, hi = enc[name].value
                assert np.all(_inside(lo, hi, np.where(closed, x, np.nan), 100.0)), name
            tau_mcp, tau_pip = link.l_OA.d[0, :, 0], link.l_OA.d[0, :, 1]
            r_lo, r_hi = MODEL.torque_ratio
            for k, g in enumerate((tau_mcp - r_lo * tau_pip, r_hi * tau_pip - tau_mcp)):  # g_lo, g_hi
                lo, hi = enc["l_OA"].partial(k)
                assert np.all(_inside(lo, hi, np.where(closed, g, np.nan), 1e3 * r_hi)), f"g {k}"
            for x in "BJGA":
                lo, hi = enc[f"s{x}"].value
                s2 = np.where(closed, np.sin(np.radians(mu[x][0])) ** 2, np.nan)
                assert np.all(_inside(lo, hi, s2, 1.0)), x


def test_cells_cover_the_domain_and_children_cover_their_parent():
    cells = domain_cells(MODEL, FIRST_CELL_DEG)
    area = np.sum((cells[:, 1] - cells[:, 0]) * (cells[:, 3] - cells[:, 2]))
    assert area == pytest.approx(80 * 90)
    kids, k = split(cells, "grid")
    assert k == 4 and np.sum((kids[:, 1] - kids[:, 0]) * (kids[:, 3] - kids[:, 2])) == pytest.approx(area)
    path = domain_cells(MODEL.replace(sweep_mode="path"), FIRST_CELL_DEG)
    assert path[0, [0, 2]].tolist() == [0, 0] and path[-1, [1, 3]].tolist() == [80, 90]
    assert np.allclose(path[1:, [0, 2]], path[:-1, [1, 3]])


@pytest.mark.parametrize("options", BOTH, ids=lambda o: o.ratio_on)
def test_artefacts_are_rejected_with_a_pose_that_violates(options):
    """Issue 9's artefacts, on the earlier model where the sampled problem accepts them."""
    de = run_optimizer("de", "experiment2", EARLIER_MODEL, seed=1)
    assert de.feasible and de.magnitude == pytest.approx(254.97, abs=0.01)
    artefacts = np.array([design_vector(ARTEFACT_1154), design_vector(de.best_design)])
    assert evaluate(artefacts, EARLIER_MODEL).feasible.all()          # the sampled problem accepts both
    wide = EARLIER_MODEL.replace(c1_limits=(-100.0, 100.0), c2_limits=(-100.0, 100.0))
    res = certify(artefacts, wide, options)
    assert not res.certified.any() and (res.violation > 0).all()
    assert set(res.failing) == {"torque_ratio"} and res.proven[1]
    for i in np.flatnonzero(res.proven):
        if np.isnan(res.pose[i]).any():  # a sign reversal: the torques take both signs in the cell
            assert _both_senses_in(artefacts[i], res.cell[i], wide, options)
            continue
        poses = np.radians([res.pose[i], (80.0, 90.0)])  # the counterexample pose really violates the ratio
        ev = assess(construct(artefacts[i:i + 1], poses, wide), wide)
        assert not ev.ratio_ok[0]


def _both_senses_in(design, cell, model, options, n=41):
    """τ_PIP (ψ's q_PIP-partial under ratio_on="direction", by central differences) takes both
    strict signs on an n × n grid of the cell: the independent check of a proof by sign reversal."""
    qm, qp = np.meshgrid(np.linspace(cell[0], cell[1], n), np.linspace(cell[2], cell[3], n))
    poses = np.radians(np.stack([qm.ravel(), qp.ravel()], axis=1))
    if options.ratio_on == "torque":
        link = construct(design[None], poses, model)
        tau_pip = link.l_OA.d[0, :, 1][link.closed[0]]
    else:
        h = np.radians([0.0, 1e-6])

        def psi(p):
            pts = construct(design[None], p, model, derivatives=False).points
            g = (pts["G"] - pts["H"]).value()[0]
            return np.arctan2(g[:, 1], g[:, 0])
        tau_pip = np.angle(np.exp(1j * (psi(poses + h) - psi(poses - h))))
    return bool((tau_pip > 0).any() and (tau_pip < 0).any())


def test_a_torque_sign_reversal_is_a_proven_failure_found_on_the_first_cover():
    """Cells that hold the ratio with τ_PIP > 0 and with τ_PIP < 0 prove a failure between them."""
    f = load_formulation("certified")
    model, options = f.apply(MODEL), f.options()
    assert evaluate(DEAD_POINT_DESIGNS, model).feasible.all()
    res = certify(DEAD_POINT_DESIGNS, model, options)
    assert not res.certified.any() and (res.violation > 0).all()
    assert (res.failing == "torque_ratio").all() and res.proven.all() and np.isnan(res.pose).all()
    for design, cell in zip(DEAD_POINT_DESIGNS, res.cell):
        assert _both_senses_in(design, cell, model, options)
    # Without the proof the same designs fail too, undecided on the finest cells along the
    # dead-point curve, after ten times the cells or more.
    slow = certify(DEAD_POINT_DESIGNS, model, options, sign_reversal=False)
    assert not slow.certified.any() and not slow.proven.any()
    assert (res.cells <= FIRST_CELL_CELLS + 64).all() and (slow.cells > 8 * res.cells).all()
    # Judged on ψ's direction, the ratio holds there (ψ does not reverse at the actuator's dead point).
    direction = certify(DEAD_POINT_DESIGNS, model, Options(options.mu_min_deg, options.mu_angles, "direction"))
    assert direction.certified.all()


@pytest.mark.parametrize("options", BOTH, ids=lambda o: o.ratio_on)
def test_the_proof_by_sign_reversal_certifies_the_same_designs(options):
    designs = np.vstack([_sampled_feasible(80, 9), published_designs(), DEAD_POINT_DESIGNS])
    with_proof, without = certify(designs, MODEL, options), certify(designs, MODEL, options, sign_reversal=False)
    assert with_proof.certified.any() and not with_proof.certified.all()
    assert np.array_equal(with_proof.certified, without.certified)
    assert (with_proof.cells <= without.cells).all()


def test_violation_is_zero_exactly_when_certified_and_sampled_violation_is_kept():
    rng = np.random.default_rng(5)
    designs = np.vstack([_sampled_feasible(30, 2), 38 + 20 * rng.random((30, 9))])
    res = certify(designs, MODEL)
    assert np.array_equal(res.violation == 0, res.certified)
    assert (res.violation[~res.certified] > 0).all()
    sampled_bad = ~res.sampled_feasible
    assert np.array_equal(res.violation[sampled_bad], evaluate(designs[sampled_bad], MODEL).violation)
    assert not res.certified[sampled_bad].any()
    assert all(res.row(i)["certified"] == bool(res.certified[i]) for i in range(len(designs)))


def _dense(model, step):
    return model.replace(sweep_step_deg=step)


def _soundness(designs, step, options):
    res = certify(designs, MODEL, options)
    cert = designs[res.certified]
    dense = evaluate(cert, _dense(MODEL, step))
    return res, cert, dense


@pytest.fixture(scope="module")
def ci_designs():
    """A few hundred sampled-feasible designs from every source (CI size)."""
    return candidates(n_random=1500, pop_size=20, n_gen=10, seeds=(0,), n_grid=20)


@pytest.mark.parametrize("options", BOTH, ids=lambda o: o.ratio_on)
def test_certified_designs_hold_on_a_dense_grid(options, ci_designs):
    res, cert, dense = _soundness(ci_designs, 0.5, options)
    assert len(cert) >= 100
    assert dense.feasible.all(), np.flatnonzero(~dense.feasible)


def _margin_ok(designs, model, step, options):
    """Designs that hold every constraint with a 1 % margin on a grid of ``step`` degrees.

    Margins: slider windows shrunk by 1 % of their width at each end; ratio in
    [1.01·lo, hi/1.01]; μ_B, μ_J, μ_G ≥ 0.9° (1 % of 90°).  When the ratio is judged on the
    torques themselves (τ ≠ 0 required), also μ_A ≥ 0.9° and one sign of τ_PIP over the grid
    (a sign change passes through τ = 0).
    """
    poses = sweep_poses(_dense(model, step))
    ok = np.ones(len(designs), bool)
    pos, neg, act = ok.copy(), ok.copy(), ok.copy()
    for i in range(0, len(designs), 20):           # blocks of designs × poses bound the memory
        for j in range(0, len(poses), 20_000):
            o, p, n, a = _margin_block(designs[i:i + 20], poses[j:j + 20_000], model)
            ok[i:i + 20] &= o
            pos[i:i + 20] &= p
            neg[i:i + 20] &= n
            act[i:i + 20] &= a
    if options.ratio_on == "torque":
        ok &= (pos | neg) & act
    return ok


def _margin_block(designs, poses, model):
    """Per design: margins hold, τ_PIP > 0, τ_PIP < 0, μ_A ≥ 0.9° — each at every pose of the block."""
    link = construct(designs, poses, model)
    (a, b), (c, d) = model.c1_limits, model.c2_limits
    lo, hi = model.torque_ratio
    c1, c2 = link.c1.v, link.c2.v
    tm, tp = link.l_OA.d[..., 0], link.l_OA.d[..., 1]
    mu = transmission_angles(designs, poses, model)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = tm / tp
    ok = (link.closed & (c1 >= a + 0.01 * (b - a)) & (c1 <= b - 0.01 * (b - a))
          & (c2 >= c + 0.01 * (d - c)) & (c2 <= d - 0.01 * (d - c))
          & (tm * tp > 0) & (r >= lo * 1.01) & (r <= hi / 1.01))
    for x in "BJG":
        ok &= mu[x] >= 0.9  # 1 % of the 90° range
    return ok.all(axis=1), (tp > 0).all(axis=1), (tp < 0).all(axis=1), (mu["A"] >= 0.9).all(axis=1)


@pytest.mark.parametrize("options", BOTH, ids=lambda o: o.ratio_on)
def test_designs_with_a_one_percent_margin_are_certified(options, ci_designs):
    good = ci_designs[_margin_ok(ci_designs, MODEL, 1.0, options)]
    assert len(good) >= 50
    res = certify(good, MODEL, options)
    assert res.certified.mean() >= 0.99


def test_published_designs_are_certified_with_windows_over_a_fine_sample():
    """With windows that hold the published designs' motion (here: sampled at 0.25°, widened
    by 0.01 mm), both are certified at their published magnitudes, the ratio judged on the
    torques themselves or on their direction.  On the earlier model (calibrated without a
    transmission requirement) the strict ratio fails them: it puts the actuator at a dead point
    (μ_A = 0, τ = 0) inside the motion, which only the direction rule leaves to μ_A."""
    d = published_designs()
    for model, strict_certifies in ((MODEL, True), (EARLIER_MODEL, False)):
        ev = evaluate(d, _dense(model, 0.25))
        model = model.replace(c1_limits=(ev.c1_range[:, 0].min() - 0.01, ev.c1_range[:, 1].max() + 0.01),
                              c2_limits=(ev.c2_range[:, 0].min() - 0.01, ev.c2_range[:, 1].max() + 0.01))
        res = certify(d, model, Options(ratio_on="direction"))
        assert res.certified.all()
        assert res.magnitude.round(2).tolist() == [31.53, 56.86]
        strict = certify(d, model)
        if strict_certifies:
            assert strict.certified.all() and strict.magnitude.round(2).tolist() == [31.53, 56.86]
        else:
            assert not strict.certified.any() and set(strict.failing) == {"torque_ratio"}


@pytest.mark.slow
def test_continuous_windows_certify_the_published_designs():
    w = continuous_windows(MODEL, options=Options(ratio_on="direction"))
    assert w["certified"] and w["margin_mm"] <= 1e-3
    assert w["magnitudes"][0] == pytest.approx(31.53, abs=5e-3) and w["magnitudes"][1] == pytest.approx(56.86, abs=5e-3)
    # The windows contain the sampled ranges of the 10° grid (the shipped windows) and more.
    assert w["c1_limits"][0] <= MODEL.c1_limits[0] and w["c1_limits"][1] >= MODEL.c1_limits[1] - 1e-8


@pytest.mark.slow
@pytest.mark.parametrize("options", BOTH, ids=lambda o: o.ratio_on)
def test_ten_thousand_certified_designs_hold_on_a_tenth_degree_grid(options):
    designs = candidates(n_random=400_000, pop_size=100, n_gen=30, seeds=(0, 1, 2), n_grid=2000)
    res, cert, dense = _soundness(designs, 0.1, options)
    assert len(cert) >= 10_000
    assert dense.feasible.all()
    # The 1 %-margin check on a 0.1° grid costs ≈ 1.6 s per design on the numpy path: a sample.
    sample = designs[np.random.default_rng(0).choice(len(designs), 300, replace=False)]
    good = sample[_margin_ok(sample, MODEL, 0.1, options)]
    assert len(good) >= 100
    assert certify(good, MODEL, options).certified.mean() >= 0.99


def test_compiled_enclosures_equal_the_numpy_ones(monkeypatch):
    pytest.importorskip("numba")
    from uhex.certify import enclosure, numba_enclosure

    rng = np.random.default_rng(11)
    designs = np.vstack([_sampled_feasible(10, 4), published_designs()])
    rows = np.repeat(designs, 40, axis=0)
    a, c, w = rng.uniform(0, 75, len(rows)), rng.uniform(0, 85, len(rows)), rng.uniform(0, 5, len(rows))
    cells = np.stack([a, a + w, c, c + w], axis=1)
    ref, got = enclosure.enclose(rows, cells, MODEL), numba_enclosure.enclose(rows, cells, MODEL)
    for k in ref:
        r = (ref[k].c, ref[k].e) if k != "psi" else ref[k]
        g = (got[k].c, got[k].e) if k != "psi" else got[k]
        for x, y in zip(r, g):
            assert np.array_equal(np.isnan(x), np.isnan(y)), k
            assert np.allclose(x, y, rtol=1e-9, atol=1e-9, equal_nan=True), k
    results = {}
    for name in ("numpy", "numba"):
        monkeypatch.setenv("UHEX_BACKEND", name)
        results[name] = certify(designs, MODEL)
    assert np.array_equal(results["numpy"].certified, results["numba"].certified)
    assert np.array_equal(results["numpy"].cells, results["numba"].cells)


@pytest.mark.parametrize("options", [Options(), Options(ratio_on="direction"),
                                     Options(ratio_on="direction", mu_min_deg=2.0, mu_angles=("B", "J", "G", "A")),
                                     Options(ratio_on="torque", mu_min_deg=5.0, mu_angles=("A", "G"))],
                         ids=["torque", "direction", "direction-mu-all", "torque-mu-AG"])
def test_compiled_cell_status_is_the_numpy_decision_on_the_compiled_forms(monkeypatch, options):
    """The bisection's compiled status (no forms written out) decides as constraint_status does, bit for bit."""
    pytest.importorskip("numba")
    from uhex.certify.check import cell_judge
    from uhex.certify.constraints import constraint_status
    from uhex.certify import numba_enclosure

    rng = np.random.default_rng(12)
    designs = np.vstack([_sampled_feasible(30, 5), published_designs(), design_vector(ARTEFACT_1154)])
    Lp = rng.uniform(38, 52, len(designs))
    owner = rng.integers(0, len(designs), 6000)
    a, c = rng.uniform(0, 79, len(owner)), rng.uniform(0, 89, len(owner))
    w = np.where(rng.random(len(owner)) < 0.5, rng.uniform(0, 1, len(owner)), rng.uniform(0, 10, len(owner)))
    w[:200] = 0.0  # points (the centres of the failing cells)
    cells = np.stack([a, np.minimum(a + w, 80), c, np.minimum(c + w, 90)], axis=1)
    ref = constraint_status(numba_enclosure.enclose(designs[owner], cells, MODEL, Lp[owner]), MODEL, options)
    monkeypatch.setenv("UHEX_BACKEND", "numba")
    got = cell_judge(designs, Lp, MODEL, options)(owner, cells)
    assert list(got) == list(ref)
    for k in ref:
        assert len(got[k]) == len(ref[k]) == (4 if k == "torque_ratio" else 3)
        for j in range(len(ref[k])):
            assert np.array_equal(got[k][j], ref[k][j]), (k, j)
    assert any(ref[k][1].any() for k in ref) and any((~ref[k][0] & ~ref[k][1]).any() for k in ref)


def test_the_path_is_inside_the_rectangle_so_grid_certified_designs_are_path_certified():
    designs = np.vstack([_sampled_feasible(40, 8), published_designs()])
    grid = certify(designs, MODEL)
    path = certify(designs, MODEL.replace(sweep_mode="path"))
    assert grid.certified.any()
    assert not (grid.certified & ~path.certified).any()
    assert (path.cells[path.certified] < grid.cells[path.certified]).all()


def _loop_bisection(designs, Lp, todo, model, options, res, min_cell_deg, initial_cell_deg, max_cells,
                    per_round=None, sign_reversal=True):
    """The numpy loop of rounds (``check._bisect``) on the compiled cell status."""
    from uhex.certify import check

    check._bisect(todo, model, res, check.cell_judge(designs, Lp, model, options, rows=todo), min_cell_deg,
                  initial_cell_deg, max_cells, per_round or check.PER_ROUND, sign_reversal)


@pytest.mark.parametrize("options, mode, limits", [
    (Options(mu_min_deg=8.0), "grid", {}),
    (Options(ratio_on="direction", mu_min_deg=8.0), "grid", {}),
    (Options(), "grid", {"max_cells": 120}),
    (Options(ratio_on="direction", mu_min_deg=2.0, mu_angles=("B", "J", "G", "A")), "path", {}),
    (Options(ratio_on="direction"), "grid", {"min_cell_deg": 0.7}),
], ids=["torque-mu8", "mu8", "torque-capped", "path-mu-all", "coarse-finest"])
def test_the_compiled_bisection_is_the_loop_of_rounds_field_by_field(monkeypatch, options, mode, limits):
    """One design per thread (numba_bisection) gives what the rounds over all designs give, bit for bit."""
    pytest.importorskip("numba")
    from uhex.certify import check

    monkeypatch.setenv("UHEX_BACKEND", "numba")
    model = MODEL.replace(sweep_mode=mode)
    designs = np.vstack([_sampled_feasible(120, 6), published_designs(), design_vector(ARTEFACT_1154),
                         DEAD_POINT_DESIGNS])
    fingers = (np.array([42.0, model.Lp]), np.array([25.0, model.Lm]))
    compiled = certify(designs, model, options, fingers=fingers, **limits)
    monkeypatch.setattr(check, "_bisect_compiled", _loop_bisection)
    loop = certify(designs, model, options, fingers=fingers, **limits)
    for k, v in vars(loop).items():
        got = getattr(compiled, k)
        assert (np.array_equal(got, v, equal_nan=True) if v.dtype != object else (got == v).all()), k
    tried = compiled.sampled_feasible
    assert compiled.certified.any() and (tried & ~compiled.certified).any()
    # every design tried is enclosed, but those whose μ fails at a corner of the sweep
    skipped = tried & (compiled.cells == 0)
    assert compiled.cells[tried & ~skipped].min() > 0 and not compiled.certified[skipped].any()
    assert all(f.startswith("transmission_") for f in compiled.failing[skipped]) and compiled.proven[skipped].all()
    reversals = compiled.proven & np.isnan(compiled.pose[:, 0]) & ~np.isnan(compiled.cell[:, 0])
    assert reversals.any() or options.ratio_on == "direction"  # the dead-point designs, on the model's finger


def test_the_compiled_bisection_is_the_same_on_one_thread_and_on_several(monkeypatch):
    """The compiled bisection gives each thread slices of the designs: the result is field by
    field that of one thread, and the threads are used."""
    numba = pytest.importorskip("numba")
    from uhex import backend
    from uhex.certify import numba_bisection

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 threads")
    monkeypatch.setenv("UHEX_BACKEND", "numba")
    pools = []
    pool_of = numba_bisection._thread_pool
    monkeypatch.setattr(numba_bisection, "_thread_pool", lambda n: pools.append(n) or pool_of(n))
    designs = np.vstack([_sampled_feasible(90, 8), published_designs(), DEAD_POINT_DESIGNS])
    options = load_formulation("certified").options()
    before = backend.get_threads()
    try:
        results = []
        for n in (1, numba.config.NUMBA_NUM_THREADS):
            backend.set_threads(n)
            results.append(certify(designs, MODEL, options))
    finally:
        backend.set_threads(before)
    assert pools and set(pools) == {numba.config.NUMBA_NUM_THREADS}
    one, several = results
    assert one.certified.any() and (one.sampled_feasible & ~one.certified).any()
    for k, v in vars(one).items():
        got = getattr(several, k)
        assert (np.array_equal(got, v, equal_nan=True) if v.dtype != object else (got == v).all()), k


@pytest.mark.parametrize("mode", ["grid", "path"])
@pytest.mark.parametrize("exact_failures", [True, False])
def test_designs_failing_the_transmission_at_a_corner_are_not_enclosed(monkeypatch, mode, exact_failures):
    """A design whose μ falls below μ_min at a corner of the sweep is not enclosed (0 cells), and
    the result is field by field the one of enclosing every design (cells aside): the same
    verdicts, and with ``exact_failures`` the same violation, failing constraint and pose."""
    from uhex.certify import check

    model = MODEL.replace(sweep_mode=mode)
    options = load_formulation("certified").options()
    designs = np.vstack([_sampled_feasible(150, 21), published_designs(), DEAD_POINT_DESIGNS])
    quick = certify(designs, model, options, exact_failures=exact_failures)
    corners = np.degrees(check._corners(model))
    assert len(corners) == (4 if mode == "grid" else 2)
    monkeypatch.setattr(check, "_corners", lambda model: np.zeros((0, 2)))
    full = certify(designs, model, options, exact_failures=exact_failures)
    skipped = quick.sampled_feasible & (quick.cells == 0)
    assert skipped.sum() >= 10 and (full.cells[skipped] > 0).all() and not full.certified[skipped].any()
    assert np.array_equal(quick.certified, full.certified) and quick.certified.sum() >= 10
    mu = transmission_angles(designs[skipped], np.radians(corners), model)
    assert np.all(np.any([(mu[x] < options.mu_min_deg).any(axis=1) for x in options.mu_angles], axis=0))
    fields = [k for k in vars(full) if k != "cells"] if exact_failures else ["certified", "sampled_feasible",
                                                                             "sampled_violation", "magnitude"]
    for k in fields:
        a, b = getattr(quick, k), getattr(full, k)
        assert (np.array_equal(a, b, equal_nan=True) if a.dtype != object else (a == b).all()), k
    enclosed = ~skipped
    assert np.array_equal(quick.cells[enclosed], full.cells[enclosed])


def test_the_product_by_a_constant_dual_is_the_general_product_bit_for_bit():
    """cmul skips only products with the constant's zero coefficients: the same bits as mul."""
    pytest.importorskip("numba")
    from numba import njit

    from uhex.certify.numba_enclosure import cmul, mul

    @njit
    def both(c, e, w):
        a = ((c, 0.0, 0.0, 0.0, 0.0, 0.0, e), (0.0,) * 7, (0.0,) * 7)
        b = ((w[0], w[1], w[2], w[3], w[4], w[5], abs(w[6])), (w[7], w[8], w[9], w[10], w[11], w[12], abs(w[13])),
             (w[14], w[15], w[16], w[17], w[18], w[19], abs(w[20])))
        return cmul(a, b), mul(a, b)

    rng = np.random.default_rng(21)
    for i in range(2000):
        scale = 10.0 ** rng.integers(-8, 8, 21)
        w = rng.normal(size=21) * scale
        if i % 10 == 0:
            w[rng.integers(0, 21)] = np.nan if i % 20 == 0 else np.inf
        got, want = both(float(rng.normal() * 10.0 ** rng.integers(-4, 4)), float(abs(rng.normal()) * 1e-12), w)
        assert np.array_equal(np.array(got), np.array(want), equal_nan=True), i


@pytest.mark.parametrize("variant", [(True, True, False), (True, False, False), (False, True, False),
                                     (False, False, False), (True, True, True)])
def test_the_tapes_shared_slots_hand_every_row_its_own_operands(variant):
    """The tape reuses slots; replayed symbolically, every row still reads the results the
    construction wrote for it (no slot overwritten while needed), the inputs are never written,
    and every output ends in its slot."""
    pytest.importorskip("numba")
    from uhex.certify.numba_lanes import _TWO_OPERANDS, INPUTS, OUTPUTS, construction, written

    rows, out = written(*variant)
    tape = construction(*variant)
    holds = {slot: slot for slot in range(len(INPUTS))}   # physical slot -> the value it holds
    for (op, result, a, b), (op2, slot, a2, b2) in zip(rows, tape.rows.tolist()):
        assert op2 == op and slot >= len(INPUTS)
        assert holds[a2] == a
        if op in _TWO_OPERANDS:
            assert holds[b2] == b
        else:
            assert b2 == b                                   # a scale factor's row, or unused
        holds[slot] = result
    assert len(tape.rows) == len(rows)
    assert [holds[s] for s in tape.outputs[tape.outputs > 0]] == [out[k] for k in OUTPUTS if k in out]
    assert tape.n_slots < rows[-1][1] + 1                    # fewer slots than one per result


def test_each_lane_operation_is_the_one_cell_operation_bit_for_bit():
    """The tape's operations on LANES cells at once give every lane the one-cell result: on
    random duals with magnitudes over 16 decades, operands that are not positive (NaN from √
    and 1/x), near-zero ones (fapply's linear fit), and NaN and ∞ coefficients (cmul's general
    product)."""
    pytest.importorskip("numba")
    from numba import njit

    from uhex.certify import numba_enclosure as one
    from uhex.certify import numba_lanes as lanes

    @njit
    def by_one_cell(op, a, b, s):
        if op == lanes.ADD:
            return one.add(a, b)
        if op == lanes.SUB:
            return one.sub(a, b)
        if op == lanes.NEG:
            return one.neg(a)
        if op == lanes.SCALE:
            return one.scale(a, s)
        if op == lanes.MUL:
            return one.mul(a, b)
        if op == lanes.CMUL:
            return one.cmul(a, b)
        if op == lanes.SQRT_:
            return one.sqrt(a)
        return one.recip(a)

    @njit
    def as_dual(w):
        return ((w[0], w[1], w[2], w[3], w[4], w[5], w[6]), (w[7], w[8], w[9], w[10], w[11], w[12], w[13]),
                (w[14], w[15], w[16], w[17], w[18], w[19], w[20]))

    @njit
    def compare(op, A, B, s, rows, n_slots):
        S = np.zeros(n_slots * lanes.DUAL)
        for l in range(lanes.LANES):
            lanes._put(S, lanes.LP, l, as_dual(A[l]))
            lanes._put(S, lanes.BC, l, as_dual(B[l]))
            S[lanes._at(lanes.SCALES) + np.uint64(lanes.FACTORS.index("Lp") * lanes.LANES + l)] = s[l]
        lanes.run(S, rows)
        same = 0
        for l in range(lanes.LANES):
            got, want = lanes._dual(S, n_slots - 1, l), by_one_cell(op, as_dual(A[l]), as_dual(B[l]), s[l])
            ok = True
            for k in range(3):
                for c in range(7):
                    x, y = got[k][c], want[k][c]
                    ok = ok and ((x == y and np.signbit(x) == np.signbit(y)) or (x != x and y != y))
            same += 1 if ok else 0
        return same

    rng = np.random.default_rng(31)
    n = len(lanes.INPUTS)
    for op in range(8):
        b = lanes.FACTORS.index("Lp") if op == lanes.SCALE else lanes.BC
        rows = np.array([[op, n, lanes.LP, b]], dtype=np.int64)
        for trial in range(300):
            A = rng.normal(size=(lanes.LANES, 21)) * 10.0 ** rng.integers(-8, 8, (lanes.LANES, 21))
            B = rng.normal(size=(lanes.LANES, 21)) * 10.0 ** rng.integers(-8, 8, (lanes.LANES, 21))
            A[:, [6, 13, 20]], B[:, [6, 13, 20]] = np.abs(A[:, [6, 13, 20]]), np.abs(B[:, [6, 13, 20]])
            if op == lanes.CMUL:  # a constant dual: only c0 and e
                A[:, 1:6], A[:, 7:] = 0.0, 0.0
            if trial % 3 == 0:   # operands near zero and just above (√ and 1/x take the linear fit or NaN)
                A[:, 0] = np.abs(A[:, 0]) * 10.0 ** rng.integers(-3, 3, lanes.LANES)
                A[:, 1:6] *= 1e-3 * np.abs(A[:, :1])
            if trial % 7 == 0:
                B[rng.integers(0, lanes.LANES), rng.integers(0, 21)] = np.nan if trial % 2 else np.inf
            s = rng.normal(size=lanes.LANES) * 10.0 ** rng.integers(-4, 4, lanes.LANES)
            assert compare(op, A, B, s, rows, n + 1) == lanes.LANES, (op, trial)


def test_the_first_covers_pose_table_is_what_fill_pose_computes_bit_for_bit():
    """The bisection fills the first cover's pose inputs (the same for every design) by copying
    rows of ``pose_table``; a copied lane must hold exactly the bits ``fill_pose`` computes
    there, for each lane and for cells of the grid cover and of random sizes."""
    pytest.importorskip("numba")
    from uhex.certify import numba_enclosure, numba_lanes as lanes
    from uhex.certify.cells import domain_cells

    rng = np.random.default_rng(5)
    a, c, w = rng.uniform(0, 79, 40), rng.uniform(0, 89, 40), rng.uniform(1e-3, 8, 40)
    cells = np.vstack([domain_cells(MODEL, 7.0), np.stack([a, np.minimum(a + w, 80), c, np.minimum(c + w, 90)], 1)])
    dseed = numba_enclosure._seed_partials(MODEL)
    table = lanes.pose_table(np.ascontiguousarray(cells, dtype=float), dseed)
    n = (lanes.COSP + 2) * lanes.DUAL
    for i, cell in enumerate(cells):
        lane = i % lanes.LANES
        computed = rng.normal(size=n)
        copied = computed.copy()
        lanes.fill_pose(computed, lane, cell, dseed)
        lanes.copy_pose(copied, lane, table[i])
        assert np.array_equal(computed.view(np.uint64), copied.view(np.uint64)), i


def test_a_cells_verdict_does_not_depend_on_its_neighbours_in_a_batch(monkeypatch):
    """Cells are judged LANES at a time; the same cells in another order and batch (and a last
    batch that is not full) get the same bits, on designs with dead points and artefacts."""
    pytest.importorskip("numba")
    from uhex.certify import numba_enclosure

    monkeypatch.setenv("UHEX_BACKEND", "numba")
    rng = np.random.default_rng(13)
    designs = np.vstack([_sampled_feasible(8, 6), published_designs(), design_vector(ARTEFACT_1154),
                         DEAD_POINT_DESIGNS])
    owner = rng.integers(0, len(designs), 1003)
    a, c, w = rng.uniform(0, 79, len(owner)), rng.uniform(0, 89, len(owner)), rng.uniform(0, 8, len(owner))
    cells = np.stack([a, np.minimum(a + w, 80), c, np.minimum(c + w, 90)], axis=1)
    perm = rng.permutation(len(owner))[:-5]
    from uhex.certify.check import cell_judge

    for options in (Options(), Options(ratio_on="direction", mu_min_deg=2.0, mu_angles=("B", "J", "G", "A"))):
        status = cell_judge(designs, np.full(len(designs), MODEL.Lp), MODEL, options)
        ref, got = status(owner, cells), status(owner[perm], cells[perm])
        for k in ref:
            for x, y in zip(ref[k], got[k]):
                x, y = np.ascontiguousarray(np.asarray(x)[perm]), np.ascontiguousarray(y)
                assert np.array_equal(x.view(np.uint8), y.view(np.uint8)), k
    ref = numba_enclosure.enclose(designs[owner], cells, MODEL)
    got = numba_enclosure.enclose(designs[owner[perm]], cells[perm], MODEL)
    for k in ref:
        r, g = ((ref[k].c, ref[k].e), (got[k].c, got[k].e)) if k != "psi" else (ref[k], got[k])
        for x, y in zip(r, g):
            assert np.array_equal(np.ascontiguousarray(x[perm]).view(np.uint8), np.ascontiguousarray(y).view(np.uint8)), k
