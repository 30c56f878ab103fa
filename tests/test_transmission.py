"""Transmission angles (issue 9 item 2): definitions, the issue's measured figures, certified bounds."""
from __future__ import annotations

import numpy as np
import pytest

from certified_designs import ARTEFACT_1154, EARLIER_MODEL
from uhex.certify import certified_min_transmission, min_transmission, transmission_angles
from uhex.certify.enclosure import enclose
from uhex.model import construct, design_vector, load_model, published_designs

MODEL = load_model()
DESIGNS = np.vstack([published_designs(), design_vector(ARTEFACT_1154)])


def test_angles_are_folded_and_match_the_closure_arguments():
    poses = np.radians(np.random.default_rng(0).uniform([0, 0], [80, 90], (50, 2)))
    mu = transmission_angles(DESIGNS, poses, MODEL)
    for v in mu.values():
        assert ((v >= 0) & (v <= 90)).all()
    # sin²μ_B = Δ1/BK², sin²μ_J = Δ2/ρ², sin²μ_G = Δ3/(GH·FG)² (the closure arguments).
    deg = np.degrees(poses)
    for i, d in enumerate(DESIGNS):
        cells = np.stack([deg[:, 0], deg[:, 0], deg[:, 1], deg[:, 1]], axis=1)
        enc = enclose(np.repeat(d[None], len(poses), 0), cells, MODEL)
        for x in "BJGA":
            lo, hi = enc[f"s{x}"].value
            s2 = np.sin(np.radians(mu[x][i])) ** 2
            ok = lo > 0  # closed there (μ = 0 where a loop does not close)
            assert np.allclose(s2[ok], 0.5 * (lo + hi)[ok], atol=1e-9)


def test_the_construction_without_derivatives_places_the_same_points_bit_for_bit():
    """transmission_angles uses construct(derivatives=False): values must not depend on the seeds."""
    rng = np.random.default_rng(3)
    designs = np.vstack([DESIGNS, DESIGNS[1] + rng.normal(0, 2.0, (200, 9))])
    poses = np.radians(rng.uniform([0, 0], [80, 90], (40, 2)))
    lengths = (rng.uniform(38, 52, len(designs)), rng.uniform(20, 30, len(designs)))
    full = construct(designs, poses, MODEL, lengths=lengths)
    lean = construct(designs, poses, MODEL, lengths=lengths, derivatives=False)
    assert lean.c1.d.shape == full.c1.v.shape + (0,)
    assert not full.closed.all() and full.closed.any()
    for k in full.points:
        assert np.array_equal(full.points[k].value(), lean.points[k].value(), equal_nan=True), k
    assert np.array_equal(full.unknowns(), lean.unknowns(), equal_nan=True)
    assert np.array_equal(full.deficit, lean.deficit)


def test_mu_b_is_the_angle_of_the_crank_against_the_slider_normal():
    poses = np.radians([[30.0, 40.0]])
    link = construct(DESIGNS[:1], poses, MODEL)
    bk = link.points["B"].value()[0, 0] - link.points["K"].value()[0, 0]
    n1 = np.array([-np.sin(-poses[0, 0]), np.cos(-poses[0, 0])])
    cos = abs(bk @ n1) / np.linalg.norm(bk)
    assert transmission_angles(DESIGNS[:1], poses, MODEL)["B"][0, 0] == pytest.approx(np.degrees(np.arccos(cos)))


def test_the_issue_measured_figures():
    """Brute-force design within 1.3° of a dead point (μ_G at the open pose); evolutionary
    within 10.5° (μ_G at q_MCP ≈ 6°, q_PIP = 0°); the 1,154 N·mm artefact at μ_G = 0.8° at
    the closed pose.  Issue 9 measured them on the earlier model, calibrated without a
    transmission requirement; the shipped model keeps μ_G ≥ 16° for both published designs."""
    sampled = min_transmission(DESIGNS, EARLIER_MODEL)["G"]
    assert sampled[0][0] == pytest.approx(1.3, abs=0.05) and sampled[1][0].tolist() == [0.0, 0.0]
    assert sampled[0][2] == pytest.approx(0.8, abs=0.05) and sampled[1][2].tolist() == [80.0, 90.0]
    lower, upper, pose = certified_min_transmission(DESIGNS, EARLIER_MODEL, angles=("G",))["G"]
    assert lower[1] == pytest.approx(10.5, abs=0.05)
    assert pose[1][0] == pytest.approx(6.0, abs=0.5) and pose[1][1] == pytest.approx(0.0, abs=0.1)
    shipped = certified_min_transmission(published_designs(), MODEL, angles=("B", "J", "G"))
    assert min(shipped[x][0].min() for x in "BJG") >= 16.0


def test_certified_minimum_brackets_a_dense_sample():
    bounds = certified_min_transmission(DESIGNS, MODEL, tol_deg=0.01)
    dense = min_transmission(DESIGNS, MODEL.replace(sweep_step_deg=0.5))
    for x, (lower, upper, pose) in bounds.items():
        assert (lower <= dense[x][0] + 1e-9).all(), x
        assert (lower <= upper).all() and (upper - lower <= 0.01 + 1e-9).all(), x
        # The upper bound is attained: μ at the returned pose is at most the upper bound.
        at = transmission_angles(DESIGNS, np.radians(pose), MODEL)[x]
        assert (np.diag(at) <= upper + 1e-6).all(), x


def test_designs_whose_loop_opens_get_a_zero_minimum_without_exhausting_memory():
    """A design whose loop does not close at a sampled pose has min μ = 0 there (no search);
    one whose loop opens only inside a cell stops at the cell cap with the lower bound 0."""
    from uhex import evaluate
    from uhex.certify.bounds import minimum_over_motion
    from uhex.certify.transmission import _mu_enclosure

    rng = np.random.default_rng(3)
    x = 10 + 90 * rng.random((400, 9))
    ev = evaluate(x, MODEL)
    open_ = x[~ev.closed_ok][:3]
    bounds = certified_min_transmission(open_, MODEL)
    for x_, (lower, upper, pose) in bounds.items():
        assert (lower == 0).all() and (upper == 0).all() and np.isfinite(pose).all(), x_
    # The search alone, capped at 500 cells per design, ends (where the enclosure is NaN, with
    # the unknown lower bound −∞) with lower bounds ≤ 0 = the true minimum.
    lower, upper, _ = minimum_over_motion(open_, MODEL, _mu_enclosure("G"), tol=0.01, max_cells=500)
    assert (lower <= 0).all() and (lower == -np.inf).any()
