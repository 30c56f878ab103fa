"""Calibration (uhex calibrate): the three stages, the model file it writes, the shipped model."""
from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from certified_designs import EARLIER
from uhex.calibration import (CalibrationError, Transmission, calibrate, parse_angles, parse_effort, parse_sigma,
                              score, slider_windows, transmission_requirement, write_model)
from uhex.calibration.settings import DEFAULT_TRANSMISSION
from uhex.calibration import fit as stage1
from uhex.calibration.windows import WINDOW_EPSILON
from uhex.certify.transmission import certified_min_transmission, transmission_angles
from uhex.cli.main import main
from uhex.errors import UhexError
from uhex.model import PUBLISHED, load_model, published_designs
from uhex import evaluate

TARGETS = [PUBLISHED["brute_force"][1], PUBLISHED["evolutionary"][1]]  # 31.53, 56.86
SPEC_SIGMA = (-1, 1, -1, -1)


def _assert_published_ok(model, rel=1e-3):
    ev = evaluate(published_designs(), model, with_clearance=True)
    assert ev.feasible.all(), ev.row(int(np.argmin(ev.feasible)))
    assert np.all(ev.penetration == 0.0)
    np.testing.assert_allclose(ev.magnitude, TARGETS, rtol=rel)


# --- the shipped model ----------------------------------------------------------------------

def test_shipped_model_reproduces_published_designs():
    m = load_model()
    _assert_published_ok(m)
    cal = m.meta.get("calibration", {})
    for key in ("seed", "opt1", "opt2", "score"):
        assert key in cal
    assert "BC + CD" in m.meta.get("caveats", "")
    assert m.sources["K"].startswith("calibrated: stage 1")
    assert m.sources["c1_limits"].startswith("calibrated: stage 2")


# --- stage 2 --------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def windowed():
    return slider_windows(load_model())


def test_stage2_windows_contain_both_published_designs(windowed):
    ev = evaluate(published_designs(), windowed)
    assert ev.sliders_ok.all() and ev.feasible.all()
    lo1, hi1 = windowed.c1_limits
    assert lo1 == pytest.approx(ev.c1_range[:, 0].min() - WINDOW_EPSILON, abs=1e-12)
    assert hi1 == pytest.approx(ev.c1_range[:, 1].max() + WINDOW_EPSILON, abs=1e-12)


@pytest.mark.parametrize("which,end", [("c1_limits", 0), ("c1_limits", 1), ("c2_limits", 0), ("c2_limits", 1)])
def test_stage2_windows_are_the_tightest(windowed, which, end):
    lo, hi = getattr(windowed, which)
    shrunk = (lo + 1e-6, hi) if end == 0 else (lo, hi - 1e-6)
    ev = evaluate(published_designs(), windowed.replace(**{which: shrunk}))
    assert not ev.feasible.all(), f"shrinking {which}[{end}] by 1e-6 mm kept both published designs feasible"


# --- stage 1 --------------------------------------------------------------------------------

def test_random_starts_are_reproducible_and_in_the_box():
    a = stage1.random_starts(3, SPEC_SIGMA, 5)
    b = stage1.random_starts(3, SPEC_SIGMA, 8)
    np.testing.assert_array_equal(a, b[:5])  # start k does not depend on how many are drawn
    assert np.all((a >= stage1.BOX_LOWER) & (a <= stage1.BOX_UPPER))
    assert not np.array_equal(a, stage1.random_starts(3, (1, 1, 1, 1), 5))


def test_stage1_broadcast_matches_one_model_per_call():
    base = load_model()
    x = np.array([[-3.0, 12.8, -85.0, 55.0, -1.7, 19.5, 50.5], [-20.0, 30.0, -100.0, 30.0, -30.0, 25.0, 30.0]])
    r = stage1.Residuals(base, SPEC_SIGMA)
    assert r.broadcast
    for a, b in zip(r._pieces_broadcast(x), r._pieces_loop(x)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_stage1_fits_the_published_magnitudes():
    """Of the first four starts some fit.  Which ones depends on the machine: the local
    optimiser's path follows the last bits of LAPACK and libm, which pick their code by the CPU
    (on an AMD EPYC only start 3 of seed 0 fits; on the machine the shipped model was calibrated
    on, all of them did)."""
    base = load_model()
    s = stage1.fit_sigma(base, SPEC_SIGMA, seed=0, starts=4)
    assert s.fits >= 1
    r = next(r for r in s.results if r.residual < 1e-6)
    assert r.residual < 1e-6 and r.penetration == 0.0 and r.closed and r.ratio_ok
    assert np.all((r.x >= stage1.BOX_LOWER) & (r.x <= stage1.BOX_UPPER))


# --- stage 1's transmission requirement ----------------------------------------------------

#: A stage-1 fit without the transmission requirement (seed 0, σ (−1, +1, −1, −1), start 11: the
#: shipped model's K, O, H, AH in 2026-12): the brute-force design's μ_G falls to 1.28° (open pose).
UNREQUIRED_FIT = np.array([-5.093926452732872, 12.223950765899106, -62.46558554869593, 58.10727001646345,
                           -0.7010687650525782, 19.116856164364695, 43.32449576772757])


def test_stage1_rejects_a_fit_whose_certified_transmission_is_below_the_threshold():
    """A fit without the requirement, whose certified min μ is about 1.3°: 5° rejects it, 1° accepts it."""
    base, x, sigma = load_model(), UNREQUIRED_FIT, SPEC_SIGMA
    ok, *_, mu = stage1.check_fit(base, x, sigma)
    assert ok and math.isnan(mu)  # no requirement: not checked
    certified = certified_min_transmission(published_designs(), stage1.fit_model(base, x, sigma), angles=("B", "J", "G"))
    lowest = min(float(v[0].min()) for v in certified.values())
    ok, *_, mu = stage1.check_fit(base, x, sigma, transmission=Transmission(min_deg=5.0))
    assert not ok and mu == pytest.approx(lowest, abs=0.02) and mu < 5.0
    ok, *_, mu = stage1.check_fit(base, x, sigma, transmission=Transmission(min_deg=1.0))
    assert ok and 1.0 <= mu == pytest.approx(lowest, abs=0.02)
    ok, *_ = stage1.check_fit(base, x, sigma, transmission=Transmission(min_deg=5.0, angles=("B", "J")))
    assert ok  # μ_B, μ_J stay far above 5°: only μ_G is low


def test_stage1_with_a_threshold_fits_above_it():
    base = load_model()
    t = Transmission(min_deg=8.0)
    s = stage1.fit_sigma(base, SPEC_SIGMA, seed=0, starts=1, transmission=t)
    assert s.fits == 1
    r = s.results[0]
    assert r.residual < 1e-6 and r.penetration == 0.0 and r.mu_min >= 8.0
    m = stage1.fit_model(base, r.x, r.sigma)
    poses = np.radians(np.stack(np.meshgrid(np.arange(0, 80.01, 0.5), np.arange(0, 90.01, 0.5)), -1).reshape(-1, 2))
    mu = transmission_angles(published_designs(), poses, m)
    assert min(mu[a].min() for a in ("B", "J", "G")) >= 8.0  # on a 0.5° grid too


def test_transmission_residuals_penalise_only_below_the_target():
    base, x = load_model(), UNREQUIRED_FIT
    off = stage1.Residuals(base, SPEC_SIGMA)
    assert off.residuals(x).shape == (1, 8)
    low = stage1.Residuals(base, SPEC_SIGMA, transmission=Transmission(min_deg=0.5, margin_deg=0.5))
    high = stage1.Residuals(base, SPEC_SIGMA, transmission=Transmission(min_deg=20.0))
    r_low, r_high = low.residuals(x)[0], high.residuals(x)[0]
    np.testing.assert_array_equal(r_low[:8], off.residuals(x)[0])
    assert np.all(r_low[8:] == 0.0)  # every sampled μ of this fit is above 1°
    assert r_high[8] > 0.0 and r_high[9] > 0.0  # μ_G of both designs is below 20.5° somewhere


def test_default_transmission_is_what_the_shipped_model_was_made_with():
    rec = load_model().meta["calibration"]
    assert DEFAULT_TRANSMISSION.min_deg == rec.get("min_transmission_deg", 0.0)
    assert DEFAULT_TRANSMISSION == transmission_requirement()
    assert transmission_requirement(20, "BJGA") == Transmission(
        min_deg=20.0, angles=("B", "J", "G", "A"), margin_deg=DEFAULT_TRANSMISSION.margin_deg,
        tol_deg=DEFAULT_TRANSMISSION.tol_deg)
    assert parse_angles("b,j,g") == ("B", "J", "G")
    for bad in ("", "BX", "BB"):
        with pytest.raises(UhexError):
            parse_angles(bad)
    for bad in (-1, 90, "x", float("nan")):
        with pytest.raises(UhexError):
            transmission_requirement(bad)


# --- a short calibration --------------------------------------------------------------------

@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cal") / "model.toml"
    rc = main(["calibrate", "--seed", "0", "--starts", "1", "--fits", "1", "--effort", "tiny",
               "--optimiser", "de", "--sigma=-1,1,-1,-1", "--out", str(out), "--quiet"])
    return rc, out


def test_short_calibration_writes_a_working_model(short_run):
    rc, out = short_run
    assert rc == 0 and out.exists()
    m = load_model(out)
    _assert_published_ok(m)
    assert m.sigma == SPEC_SIGMA
    assert np.all((np.array([*m.K, *m.O, *m.H, m.AH]) >= stage1.BOX_LOWER)
                  & (np.array([*m.K, *m.O, *m.H, m.AH]) <= stage1.BOX_UPPER))


def test_short_calibration_records_what_it_reached(short_run):
    _, out = short_run
    doc = tomllib.loads(out.read_text())
    cal = doc["meta"]["calibration"]
    assert cal["seed"] == 0 and cal["starts"] == 1
    assert cal["fits_per_sigma"] == [1] and cal["sigma_patterns"] == [list(SPEC_SIGMA)]
    for key in ("opt1", "opt2", "score"):
        assert math.isfinite(cal[key])
    assert cal["score"] == pytest.approx(score(cal["opt1"], cal["opt2"]))
    assert cal["effort_pop_size"] == 12 and cal["effort_generations"] == 3
    assert "differential_evolution" in cal["optimiser"]
    assert "BC + CD" in doc["meta"]["caveats"] and "31.65" in doc["meta"]["caveats"]
    assert doc["hand"]["K"]["source"] == "calibrated: stage 1 fit, seed 0, sigma (-1, +1, -1, -1), start 0"
    assert doc["finger"]["Lp"]["source"].startswith("anthropometric")


def test_calibrate_refuses_to_overwrite(short_run, capsys):
    _, out = short_run
    before = out.read_text()
    rc = main(["calibrate", "--starts", "1", "--sigma=-+--", "--effort", "tiny", "--out", str(out), "--quiet"])
    assert rc == 2
    assert "--force" in capsys.readouterr().err
    assert out.read_text() == before


def test_write_model_is_atomic_and_guarded(tmp_path):
    m = load_model()
    p = tmp_path / "m.toml"
    write_model(m, p)
    with pytest.raises(UhexError):
        write_model(m, p)
    write_model(m, p, force=True)
    assert load_model(p) == m
    assert [f.name for f in tmp_path.iterdir()] == ["m.toml"]  # no temporary left behind


@pytest.mark.parametrize("argv", [
    ["--starts", "0"],
    ["--fits", "-1"],
    ["--seed", "x"],
    ["--effort", "bogus"],
    ["--effort", "2:0"],
    ["--sigma=1,2,3"],
    ["--optimiser", "nope"],
    ["--base-model", "/nonexistent/model.toml"],
    ["--out", "/nonexistent-folder/m.toml"],
    ["--min-transmission", "x"],
    ["--min-transmission", "-1"],
    ["--min-transmission", "90"],
    ["--min-transmission", "inf"],
    ["--transmission-angles", "BX"],
])
def test_bad_options_exit_2(argv, tmp_path, capsys):
    argv = ["calibrate", "--quiet", *argv]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "m.toml")]
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own errors
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith("uhex: error:") and err.count("\n") == 1
    assert not (tmp_path / "m.toml").exists()


def test_no_fit_is_a_clean_error():
    with pytest.raises(CalibrationError, match="none of"):
        calibrate(load_model(), seed=0, starts=1, fits=1, effort="tiny", sigmas=[(1, 1, 1, 1)], optimiser="de")


def test_parsers():
    assert parse_sigma("-1,1,-1,-1") == SPEC_SIGMA == parse_sigma("-+--") == parse_sigma("−1,+1,−1,−1")
    with pytest.raises(UhexError):
        parse_sigma("-1,1,-1")
    e = parse_effort("200:80:2")
    assert (e.pop_size, e.n_gen, e.seeds) == (200, 80, 2)
    assert parse_effort("default").pop_size > 0
    assert score(31.65, 56.9) == 0.0 and score(None, 56.9) == math.inf


def test_project_optimisers_plug_in():
    pytest.importorskip("uhex.optimisers.runner")
    from uhex.calibration.choose import EFFORTS, resolve_optimiser, search_optimum

    m = load_model()
    used, _ = resolve_optimiser("auto", m, EFFORTS["tiny"])
    assert used in ("project", "de")
    o = search_optimum("experiment2", m, EFFORTS["tiny"], "bbbc", seed=0)
    assert o.optimiser == "bbbc" and o.evaluations > 0


@pytest.mark.slow
def test_default_calibration_reproduces_the_shipped_model():
    """The shipped model is the output of `uhex calibrate` with its recorded seed and effort."""
    shipped = load_model()
    rec = shipped.meta["calibration"]
    cal = calibrate(load_model(), seed=rec["seed"], starts=rec["starts"], fits=rec["fits_requested"],
                    effort=rec["effort"], transmission=transmission_requirement(
                        rec.get("min_transmission_deg", 0.0), rec.get("min_transmission_angles")))
    m = cal.model
    for name in ("K", "O", "H"):
        np.testing.assert_allclose(getattr(m, name), getattr(shipped, name), rtol=1e-9)
    assert m.AH == pytest.approx(shipped.AH, rel=1e-9) and m.sigma == shipped.sigma
    np.testing.assert_allclose(m.c1_limits, shipped.c1_limits, rtol=1e-9)
    np.testing.assert_allclose(m.c2_limits, shipped.c2_limits, rtol=1e-9)


# --- the shipped model's transmission requirement, and the earlier model without it ------------


def test_shipped_model_keeps_its_transmission_and_the_published_magnitudes():
    from uhex.problem.formulation import load_formulation

    m = load_model()
    _assert_published_ok(m, rel=1e-9)
    rec = m.meta["calibration"]
    need = rec["min_transmission_deg"]
    assert need == DEFAULT_TRANSMISSION.min_deg == 16.0 and rec["min_transmission_angles"] == ["B", "J", "G"]
    assert min(min(rec["published_min_transmission_deg"][a]) for a in "BJG") >= need
    lowest = stage1.certified_mu_min(m, Transmission(min_deg=need))  # independently of the record
    assert lowest >= need
    f = load_formulation("certified")
    assert need <= f.mu_min_deg < lowest and f.ratio_on == "torque"
    v = f.evaluate(published_designs(), m)
    assert v.feasible.all()
    np.testing.assert_allclose(v.magnitude, TARGETS, rtol=1e-9)


def test_earlier_model_certifies_the_published_designs_only_on_the_torque_direction():
    """Calibrated without a transmission requirement, the earlier model puts the actuator at a dead
    point (μ_A = 0) inside both published designs' motion: the strict ratio cannot certify them."""
    from uhex.problem.formulation import load_formulation

    m = load_model(EARLIER / "uhex-mu0.toml")
    _assert_published_ok(m, rel=1e-9)
    assert m.meta["calibration"].get("min_transmission_deg", 0.0) == 0.0
    forms = EARLIER / "uhex-mu0-formulations.toml"
    direction = load_formulation(f"{forms}:certified_direction").evaluate(published_designs(), m)
    assert direction.feasible.all()
    np.testing.assert_allclose(direction.magnitude, TARGETS, rtol=1e-9)
    strict = load_formulation(f"{forms}:certified").evaluate(published_designs(), m)
    assert not strict.feasible.any()


@pytest.mark.slow
def test_earlier_formulations_file_is_what_the_command_writes():
    from uhex.calibration.candidate import candidate_formulations

    text = candidate_formulations(str(EARLIER / "uhex-mu0.toml"))
    assert text == (EARLIER / "uhex-mu0-formulations.toml").read_text()
