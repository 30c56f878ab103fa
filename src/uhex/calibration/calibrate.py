"""The whole calibration: stage 1 (fit), stage 2 (slider windows), stage 3 (choose), and the
model file that records what it reached (spec, "Calibration of the constants").

:func:`calibrate` returns a :class:`Calibration` whose ``model`` carries every constant
with its source and a ``[meta.calibration]`` record; :func:`write_model` writes it
atomically.
"""
from __future__ import annotations

import contextlib
import datetime as _dt
import math
import os
import tempfile
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..certify.transmission import ANGLES, certified_min_transmission
from ..errors import UhexError
from ..model import ModelConstants, model_from_dict, model_to_toml, published_designs
from ..backend import evaluate
from . import choose as stage3
from . import fit as stage1
from . import windows as stage2
from .settings import DEFAULT_EFFORT, DEFAULT_FITS, DEFAULT_SEED, DEFAULT_STARTS, DEFAULT_TRANSMISSION
from .windows import CalibrationError

#: The two known properties of this reconstruction (spec, "Known properties of this
#: reconstruction"), written into every calibrated model file; {opt1}, {opt2}: what this
#: calibration's stage-3 search reached.
CAVEATS = (
    "This is a reconstruction, not the original U-HEx geometry (Sarac et al. 2017 is not public): "
    "K, O, H, AH, the branch signs and the slider windows were fitted so that the two published "
    "designs give the published magnitudes 31.53 and 56.86 N*mm, feasible and clear of the hand. "
    "Known properties: (1) slider I is prismatic along the proximal phalanx, so BC and CD act on "
    "the linkage only through their sum BC + CD; BC alone only moves the contact point I along the "
    "bar and so shifts c1 (it matters only through the c1 window). (2) Experiment 2 is reproduced "
    "approximately (this calibration's search found {opt2} against the paper's {paper2:g}, {opt2_off}); "
    "experiment 1 is not: its optimum lies well above the paper's {paper1:g} (this "
    "calibration's search found {opt1}), because nothing in this model pins BC, CD and FG at the "
    "bounds where the paper's optimum sits. Do not mistake this model for the original geometry: an "
    "exact reproduction needs the original drawing, and this model file is where it would go."
)


def caveats(opt1: float | None, opt2: float | None) -> str:
    f = lambda x: "no feasible design" if x is None else f"{x:.2f}"  # noqa: E731
    paper1, paper2 = stage3.PAPER_OPTIMA["experiment1"], stage3.PAPER_OPTIMA["experiment2"]
    off = "no feasible design" if opt2 is None else f"{100 * (opt2 / paper2 - 1):+.0f}%"
    return CAVEATS.format(opt1=f(opt1), opt2=f(opt2), opt2_off=off, paper1=paper1, paper2=paper2)


Progress = Callable[[str, int, int, str], None]  # (stage, done, total, text)


@dataclass
class Calibration:
    model: ModelConstants                     # the chosen, calibrated model (sources + meta)
    summaries: list[stage1.SigmaSummary]
    fits: list[stage1.StartResult]            # distinct fits, (σ, start) order
    candidates: list[stage3.Candidate]
    chosen: stage3.Candidate
    chosen_fit: stage1.StartResult
    optimiser: str
    optimiser_reason: str
    effort: stage3.Effort
    wall_time_s: float
    stage_times_s: dict = field(default_factory=dict)


def _sigma_text(sigma) -> str:
    return "(" + ", ".join(f"{s:+d}" for s in sigma) + ")"


def _version() -> str:
    """The installed uhex's version; "unknown" when run from sources that are not installed."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("uhex")
    except PackageNotFoundError:
        return "unknown"


def calibrate(base: ModelConstants, *, seed: int = DEFAULT_SEED, starts: int = DEFAULT_STARTS,
              fits: int = DEFAULT_FITS, effort: str | stage3.Effort = DEFAULT_EFFORT,
              sigmas=None, optimiser: str = "auto", jobs: int = 1, progress: Progress | None = None,
              command: str | None = None, transmission: stage1.Transmission = DEFAULT_TRANSMISSION) -> Calibration:
    """Run the three stages on top of ``base`` (its finger, sweep, statics and clearance).

    ``jobs`` > 1 fits the sign patterns in that many processes (the result is the same:
    each pattern's starts depend only on the seed and the pattern).  ``transmission``: stage 1's
    μ requirement (:func:`transmission_requirement`; the settings' default is off).
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UhexError(f"seed must be a non-negative integer, got {seed!r}")
    if isinstance(starts, bool) or not isinstance(starts, (int, np.integer)) or starts < 1:
        raise UhexError(f"starts must be a positive integer, got {starts!r}")
    if isinstance(fits, bool) or not isinstance(fits, (int, np.integer)) or fits < 1:
        raise UhexError(f"fits must be a positive integer, got {fits!r}")
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 1:
        raise UhexError(f"jobs must be a positive integer, got {jobs!r}")
    effort = stage3.parse_effort(effort)
    sigmas = stage1.SIGMA_PATTERNS if sigmas is None else tuple(tuple(int(v) for v in s) for s in sigmas)
    if not sigmas:
        raise UhexError("no sign pattern to fit")
    note = progress or (lambda *a: None)
    t0 = time.perf_counter()
    times = {}

    # Stage 1 -----------------------------------------------------------------------------
    total = starts * len(sigmas)
    if jobs > 1 and len(sigmas) > 1:
        summaries = _fit_parallel(base, sigmas, seed, starts, jobs, note, transmission)
    else:
        summaries = []
        count = {"done": 0, "fits": 0}
        for sigma in sigmas:
            count["fits"] = 0

            def tick(r, sigma=sigma):
                count["done"] += 1
                count["fits"] += int(r.fit)
                note("stage 1: fit", count["done"], total, f"σ={_sigma_text(sigma)}: {count['fits']} fit(s)")

            summaries.append(stage1.fit_sigma(base, sigma, seed, starts, transmission=transmission, progress=tick))
    times["stage1"] = time.perf_counter() - t0
    backend = summaries[0].backend
    distinct = stage1.distinct_fits(summaries)
    if not distinct:
        need = "" if not transmission.on else f" with min transmission {transmission.min_deg:g}°"
        raise CalibrationError(f"stage 1: none of {total} starts fits (seed {seed}){need}; try more --starts, "
                               "another --seed" + (" or a lower --min-transmission" if need else ""))

    # Stages 2 and 3 ------------------------------------------------------------------------
    t1 = time.perf_counter()
    optimiser_used, reason = stage3.resolve_optimiser(optimiser, base, effort)
    chosen_fits = distinct[:fits]
    candidates = []
    for i, r in enumerate(chosen_fits):
        note("stage 3: choose", i, len(chosen_fits), f"scoring fit {i + 1}/{len(chosen_fits)} "
             f"(σ={_sigma_text(r.sigma)}, start {r.start})")
        m = stage2.slider_windows(stage1.fit_model(base, r.x, r.sigma))
        candidates.append(stage3.score_candidate(i, m, effort, optimiser_used, seed))
        c = candidates[-1]
        note("stage 3: choose", i + 1, len(chosen_fits), f"fit {i + 1}: opt1 {_fmt(c.opt1.magnitude)}, "
             f"opt2 {_fmt(c.opt2.magnitude)}, score {c.score:.4f}")
    times["stage2+3"] = time.perf_counter() - t1
    chosen = stage3.choose(candidates)
    chosen_fit = chosen_fits[chosen.index]
    wall = time.perf_counter() - t0
    cal = Calibration(model=chosen.model, summaries=summaries, fits=distinct, candidates=candidates, chosen=chosen,
                      chosen_fit=chosen_fit, optimiser=optimiser_used, optimiser_reason=reason, effort=effort,
                      wall_time_s=wall, stage_times_s=times)
    cal.model = _annotate(cal, base, seed, starts, fits, backend, command, jobs, transmission)
    verify(cal.model, transmission)
    return cal


def _fit_one(args):
    base, sigma, seed, starts, transmission = args
    return stage1.fit_sigma(base, sigma, seed, starts, transmission=transmission)


def _fit_parallel(base, sigmas, seed, starts, jobs, note, transmission) -> list[stage1.SigmaSummary]:
    """Stage 1 with one process per sign pattern at a time; results in the patterns' order."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    total = starts * len(sigmas)
    out: dict[int, stage1.SigmaSummary] = {}
    with ProcessPoolExecutor(max_workers=min(jobs, len(sigmas))) as pool:
        futures = {pool.submit(_fit_one, (base, s, seed, starts, transmission)): i for i, s in enumerate(sigmas)}
        for f in as_completed(futures):
            s = out[futures[f]] = f.result()
            note("stage 1: fit", starts * len(out), total, f"σ={_sigma_text(s.sigma)}: {s.fits} fit(s)")
    return [out[i] for i in range(len(sigmas))]


def _fmt(x) -> str:
    return "none feasible" if x is None else f"{x:.4f}"


def _num(x) -> float:
    """A TOML-safe float (NaN stands for "none")."""
    return float("nan") if x is None else float(x)


def published_transmission(model: ModelConstants, tol_deg: float) -> dict[str, list[float]]:
    """Certified lower bounds of min μ_B, μ_J, μ_G, μ_A over the continuous motion, per published
    design (brute force, evolutionary), degrees."""
    mins = certified_min_transmission(published_designs(), model, tol_deg=tol_deg)
    return {x: [max(0.0, float(v)) for v in mins[x][0]] for x in ANGLES}  # μ ≥ 0: no −1e-9 rounding guard


def _annotate(cal: Calibration, base: ModelConstants, seed, starts, fits, backend, command,
              jobs, transmission: stage1.Transmission) -> ModelConstants:
    """The chosen model with every source and the calibration record."""
    r, c = cal.chosen_fit, cal.chosen
    fit_src = f"calibrated: stage 1 fit, seed {seed}, sigma {_sigma_text(r.sigma)}, start {r.start}"
    win_src = (f"calibrated: stage 2, tightest window over both published designs' sweeps, "
               f"widened by {stage2.WINDOW_EPSILON:g} mm")
    keep = ("Lp", "Lm", "step_deg", "mode", "torque_ratio")
    sources = {k: base.sources.get(k, "base model") for k in keep}
    sources.update({"K": fit_src, "O": fit_src, "H": fit_src, "AH": fit_src,
                    "sigma": f"calibrated: stage 1, sign pattern of the chosen fit (seed {seed}, start {r.start})",
                    "c1_limits": win_src, "c2_limits": win_src})
    ev = evaluate(published_designs(), c.model, with_clearance=True)
    s1 = stage1
    record = {
        "seed": int(seed),
        "starts": int(starts),
        "starts_note": "random starts per sign pattern, uniform in the plausibility box",
        "box": "K, H: x in [-60, 0], y in [10, 40]; O: x in [-160, -20], y in [10, 60]; AH in [10, 60] (mm)",
        "sigma_patterns": [list(s.sigma) for s in cal.summaries],
        "fits_per_sigma": [int(s.fits) for s in cal.summaries],
        "fits_found": int(sum(s.fits for s in cal.summaries)),
        "fits_distinct": len(cal.fits),
        "fits_scored": len(cal.candidates),
        "fits_requested": int(fits),
        "chosen_sigma": list(r.sigma),
        "chosen_start": int(r.start),
        "opt1": _num(c.opt1.magnitude),
        "opt2": _num(c.opt2.magnitude),
        "score": float(c.score),
        "opt1_design": [float(v) for v in c.opt1.design] if c.opt1.design else [],
        "opt2_design": [float(v) for v in c.opt2.design] if c.opt2.design else [],
        "opt1_found_by": c.opt1.optimiser,
        "opt2_found_by": c.opt2.optimiser,
        "score_formula": "|ln(opt1/31.65)| + |ln(opt2/56.9)|",
        "candidate_starts": [int(cal.fits[k.index].start) for k in cal.candidates],
        "candidate_opt1": [_num(k.opt1.magnitude) for k in cal.candidates],
        "candidate_opt2": [_num(k.opt2.magnitude) for k in cal.candidates],
        "candidate_score": [float(k.score) for k in cal.candidates],
        "optimiser": {"project": "uhex GA and BB-BC (uhex.optimisers.runner.run_optimizer), best of both",
                      "ga": "uhex GA (uhex.optimisers.runner.run_optimizer)",
                      "bbbc": "uhex BB-BC (uhex.optimisers.runner.run_optimizer)",
                      "de": "scipy.optimize.differential_evolution (best1bin, deferred updating; feasible: "
                            "-|tau|, infeasible: 1e6 + violation)"}[cal.optimiser],
        "optimiser_reason": cal.optimiser_reason,
        "effort": cal.effort.name,
        "effort_pop_size": cal.effort.pop_size,
        "effort_generations": cal.effort.n_gen,
        "effort_seeds": [int(seed) + k for k in range(cal.effort.seeds)],
        "effort_evaluations": int(sum(k.opt1.evaluations + k.opt2.evaluations for k in cal.candidates)),
        "stage1_method": (f"scipy.optimize.least_squares (trf, box bounds): feasibility, fit, polish; "
                          f"penalty weight {s1.PENALTY_WEIGHT:g}, clearance margin {s1.CLEARANCE_MARGIN:g} mm, "
                          f"ratio margin {s1.RATIO_MARGIN:g}; fit = magnitudes within {s1.MAGNITUDE_TOL:g}, "
                          f"closed, ratio in range, clearance penetration 0"
                          + ("" if not transmission.on else f", certified mu_{'/'.join(transmission.angles)} "
                             f">= {transmission.min_deg:g} deg; mu penalty target +{transmission.margin_deg:g} deg")),
        "min_transmission_deg": transmission.min_deg,
        "min_transmission_angles": list(transmission.angles),
        "min_transmission": transmission.describe(),
        "published_min_transmission_deg": published_transmission(c.model, transmission.tol_deg),
        "stage1_backend": backend,
        "window_epsilon_mm": stage2.WINDOW_EPSILON,
        "published_magnitudes": [float(v) for v in ev.magnitude],
        "published_penetration_mm": [float(v) for v in ev.penetration],
        "wall_time_s": round(float(cal.wall_time_s), 1),
        "jobs": int(jobs),
        "stage1_time_s": round(float(cal.stage_times_s["stage1"]), 1),
        "stage23_time_s": round(float(cal.stage_times_s["stage2+3"]), 1),
        "uhex_version": _version(),
        "date": _dt.date.today().isoformat(),
    }
    if command:
        record["command"] = command
    meta = {
        "name": "uhex-calibrated",
        "description": ("U-HEx linkage reconstruction (docs/model.md) with its unpublished constants "
                        "from `uhex calibrate`"),
        "caveats": caveats(c.opt1.magnitude, c.opt2.magnitude),
        "calibration": record,
    }
    return c.model.replace(sources=sources, meta=meta)


def verify(model: ModelConstants, transmission: stage1.Transmission = stage1.OFF) -> None:
    """Both published designs feasible, clear, at the published magnitudes and (with a transmission
    requirement) keeping the required μ, read back from TOML."""
    back = model_from_dict(tomllib.loads(model_to_toml(model)))
    if back != model:
        raise CalibrationError("the calibrated model does not survive a round trip through TOML")
    ev = evaluate(published_designs(), back, with_clearance=True)
    if not np.all(ev.feasible):
        raise CalibrationError("check: a published design is infeasible under the calibrated model")
    if not np.all(np.asarray(ev.penetration) == 0.0):
        raise CalibrationError("check: a published design is not clear under the calibrated model")
    if np.max(np.abs(ev.magnitude - stage1.TARGETS)) >= stage1.MAGNITUDE_TOL:
        raise CalibrationError("check: the published magnitudes are not reproduced")
    if transmission.on and stage1.certified_mu_min(back, transmission) < transmission.min_deg:
        raise CalibrationError(f"check: a published design's transmission angle falls below "
                               f"{transmission.min_deg:g}° under the calibrated model")


def write_model(model: ModelConstants, path: str | Path, *, force: bool = False) -> Path:
    """Write ``model`` to ``path`` atomically (temporary file in the same folder + os.replace)."""
    path = Path(path)
    if path.exists() and not force:
        raise UhexError(f"{str(path)!r} exists (use --force to overwrite it)")
    if path.is_dir():
        raise UhexError(f"{str(path)!r} is a folder")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise UhexError(f"cannot write {str(path)!r}: folder {str(folder)!r} does not exist")
    text = model_to_toml(model)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise UhexError(f"cannot write {str(path)!r}: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:  # on any failure or interrupt, leave no temporary file (after os.replace there is none)
        with contextlib.suppress(OSError):
            os.unlink(tmp)
    return path


def summary_lines(cal: Calibration) -> list[str]:
    """A short human-readable account of a calibration."""
    rec = cal.model.meta["calibration"]
    lines = [f"stage 1 transmission requirement: {rec['min_transmission']}",
             "stage 1 fits per sign pattern (σ1, σ2, σ3, σ4):"]
    for s in cal.summaries:
        lines.append(f"  {_sigma_text(s.sigma)}: {s.fits}/{s.starts}")
    m = cal.model
    lines += [
        f"distinct fits: {len(cal.fits)}; scored: {len(cal.candidates)} "
        f"({cal.optimiser}, {cal.effort.describe()})",
    ]
    for k in cal.candidates:
        lines.append(f"  fit {k.index + 1} (start {cal.fits[k.index].start}): opt1 {_fmt(k.opt1.magnitude)}, "
                     f"opt2 {_fmt(k.opt2.magnitude)}, score {k.score:.4f}")
    lines += [
        f"chosen: σ={_sigma_text(m.sigma)}, start {rec['chosen_start']}",
        f"  K = ({m.K[0]:.6f}, {m.K[1]:.6f}), O = ({m.O[0]:.6f}, {m.O[1]:.6f}), "
        f"H = ({m.H[0]:.6f}, {m.H[1]:.6f}), AH = {m.AH:.6f}",
        f"  c1 ∈ [{m.c1_limits[0]:.6f}, {m.c1_limits[1]:.6f}], c2 ∈ [{m.c2_limits[0]:.6f}, {m.c2_limits[1]:.6f}]",
        "  published designs' certified min μ over the motion (brute force, evolutionary): "
        + ", ".join(f"μ_{x} {v[0]:.2f}°/{v[1]:.2f}°" for x, v in rec["published_min_transmission_deg"].items()),
        f"  opt1 = {_fmt(cal.chosen.opt1.magnitude)} (paper 31.65), opt2 = {_fmt(cal.chosen.opt2.magnitude)} "
        f"(paper 56.9), score = {cal.chosen.score:.4f}",
        f"wall time: {cal.wall_time_s:.1f} s (stage 1 {cal.stage_times_s['stage1']:.1f} s, "
        f"stages 2-3 {cal.stage_times_s['stage2+3']:.1f} s)",
    ]
    if not math.isfinite(cal.chosen.score):
        lines.append("warning: no candidate had a feasible optimum in both spaces")
    return lines
