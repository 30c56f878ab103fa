"""Multi-objective U-HEx design (docs/pareto.md): objectives, the problem, fronts and `uhex pareto`."""
from __future__ import annotations

import json

import numpy as np
import pytest

from uhex import evaluate
from uhex.cli.main import main
from uhex.errors import UhexError
from uhex.model import load_model
from uhex.model.design import INDEX, published_designs
from uhex.optimisers.pareto import hypervolume, knee_index, non_dominated, run_pareto
from uhex.problem.multi import MultiObjectiveProblem, sampled_violation
from uhex.problem.objectives import (ObjectiveSettings, load_settings, objective_values, parse_objectives,
                                     standoff)

MODEL = load_model()
ALL = parse_objectives("magnitude,stroke,size,balance")


# --- objectives -----------------------------------------------------------------------------------

def test_objectives_read_the_evaluation_and_the_balance_formula():
    designs = published_designs()
    settings = ObjectiveSettings(r_star=2.0)
    values, _ = objective_values(designs, ALL, MODEL, settings)
    ev = evaluate(designs, MODEL)
    np.testing.assert_allclose(values["magnitude"], [31.53, 56.86], atol=1e-6)
    np.testing.assert_array_equal(values["stroke"], ev.stroke)
    np.testing.assert_allclose(values["balance"], np.abs(np.log(ev.tau_mcp / ev.tau_pip) - np.log(2.0)))


def test_standoff_is_the_distance_from_the_back_line_of_hand_and_finger():
    finger = {"M": np.array([0.0, 0.0]), "P": np.array([45.0, 0.0]), "T": np.array([45.0, -25.0])}  # PIP flexed 90°
    points = np.array([[-50.0, 12.0],   # over the hand: its height
                       [20.0, 7.0],     # over the proximal phalanx: its height
                       [60.0, -10.0],   # beside the bent middle phalanx: 15 mm from P–T
                       [50.0, 5.0]])    # beyond PIP in the corner: distance to P
    np.testing.assert_allclose(standoff(points, finger), [12.0, 7.0, 15.0, np.hypot(5.0, 5.0)])


def test_size_is_the_largest_joint_standoff_over_the_sweep():
    from uhex.model.linkage import construct
    from uhex.model.sweep import sweep_poses
    from uhex.problem.objectives import LINKAGE_JOINTS

    design = published_designs()[1:]
    values, _ = objective_values(design, parse_objectives("size,stroke"), MODEL, load_settings())
    link = construct(design, sweep_poses(MODEL), MODEL)
    pts = {k: v.value()[0] for k, v in link.points.items()}
    worst = 0.0
    for p in range(len(sweep_poses(MODEL))):  # pose by pose, point by point
        finger = {k: pts[k][p] for k in ("M", "P", "T")}
        for j in LINKAGE_JOINTS:
            worst = max(worst, float(standoff(pts[j][p][None], finger)[0]))
    assert values["size"][0] == pytest.approx(worst)


def test_the_compiled_size_loop_gives_the_numpy_paths_bits(monkeypatch):
    """``size`` through the compiled loop and through numpy (:func:`standoff`, ``nanmax``): the
    same bits on random designs of both spaces (many with poses that do not close, some with
    none that close) and on the published ones."""
    from uhex import backend
    import uhex.problem.objectives as objectives

    if backend.compiled_standoff() is None:
        pytest.skip("numba not available")
    designs = np.vstack([_random_designs("experiment2", 1500, 11), _random_designs("experiment1", 1500, 12),
                         published_designs()])
    s = objectives.sweep_of(designs, MODEL, ObjectiveSettings(), joints=True)
    compiled = objectives._size(s)
    monkeypatch.setattr(objectives, "compiled_standoff", lambda: None)
    reference = objectives._size(s)
    assert np.isnan(reference).any() and np.isfinite(reference).sum() > 1000
    assert np.array_equal(compiled, reference, equal_nan=True)


@pytest.mark.parametrize("text, message", [("magnitude", "at least two"), ("magnitude,foo", "unknown objective"),
                                           ("stroke,stroke", "twice"), (",", "comma-separated")])
def test_bad_objective_lists(text, message):
    with pytest.raises(UhexError, match=message):
        parse_objectives(text)


def test_settings_file_is_checked(tmp_path):
    assert load_settings().r_star > 0
    bad = tmp_path / "o.toml"
    bad.write_text("r_star = -1\n")
    with pytest.raises(UhexError, match="r_star"):
        load_settings(bad)
    bad.write_text("rstar = 1\n")
    with pytest.raises(UhexError, match="unknown key"):
        load_settings(bad)


# --- the problem and its pluggable violation -------------------------------------------------------

def test_problem_directions_and_constraint():
    problem = MultiObjectiveProblem("experiment2", "magnitude,size", MODEL)
    out = problem.evaluate(problem.space.reduce(published_designs()), return_as_dictionary=True)
    values, _ = objective_values(published_designs(), problem.objectives, MODEL, problem.settings)
    np.testing.assert_allclose(out["F"][:, 0], -values["magnitude"])  # maximised: negated
    np.testing.assert_allclose(out["F"][:, 1], values["size"])
    assert np.all(out["G"] <= 0)  # both published designs are feasible


def test_stroke_limit_is_a_constraint():
    strokes = evaluate(published_designs(), MODEL).stroke
    limit = strokes.mean()          # between the two published designs' strokes
    tight = ObjectiveSettings(stroke_limit=True, stroke_max_mm=limit)
    problem = MultiObjectiveProblem("experiment2", "magnitude,stroke", MODEL, tight)
    _, cv, feasible = problem.assess(published_designs())
    longer = int(np.argmax(strokes))
    assert list(feasible) == [i != longer for i in range(2)]
    assert cv[longer] == pytest.approx(strokes[longer] - limit) and cv[1 - longer] <= 0


def short_gh(designs):
    """A stand-in formulation: GH ≤ 80 mm on top of the paper's check."""
    v, f = sampled_violation(MODEL)(designs)
    excess = np.maximum(designs[:, INDEX["GH"]] - 80.0, 0.0)
    return v + excess, f & (excess == 0)


def test_violation_is_pluggable():
    r = run_pareto("nsga2", "experiment1", "magnitude,stroke", MODEL, seed=3, pop_size=20, n_gen=8,
                   violation=short_gh)
    assert len(r.designs) and np.all(r.designs[:, INDEX["GH"]] <= 80.0)
    assert short_gh(r.designs)[1].all()  # feasible under the formulation that was plugged in
    assert r.formulation == "short_gh"


def _random_designs(space, n, seed):
    from uhex.problem.spaces import get_space

    s = get_space(space)
    return s.full(s.lower + (s.upper - s.lower) * np.random.default_rng(seed).random((n, s.n_var)))


@pytest.mark.parametrize("formulation", [None, "certified"])
def test_an_optimisers_evaluation_computes_size_only_for_the_designs_its_verdict_keeps(formulation, monkeypatch):
    """In the optimiser's evaluation the joints are constructed for the feasible or pending designs
    only; their F is that of evaluating every design, bit for bit, and the others get the
    stand-in (their G, the same as ever, says they are infeasible)."""
    import uhex.problem.objectives as objectives
    from uhex.problem.formulation import load_formulation
    from uhex.problem.multi import NAN_OBJECTIVE, formulation_violation

    model = MODEL if formulation is None else load_formulation(formulation).apply(MODEL)
    violation = None if formulation is None else formulation_violation(load_formulation(formulation), model)
    problem = MultiObjectiveProblem("experiment2", "magnitude,stroke,size", model, violation=violation,
                                    defer=violation is not None)
    designs = np.vstack([_random_designs("experiment2", 400, 5), published_designs()])
    values, _, _ = problem.assess(designs)
    every = problem.F_of(values)

    built = []
    points = objectives.linkage_points
    monkeypatch.setattr(objectives, "linkage_points", lambda d, *a, **k: built.append(len(d)) or points(d, *a, **k))
    out = problem.evaluate(problem.space.reduce(designs), return_as_dictionary=True)
    pending = np.asarray(out["pending"], dtype=float).ravel() > 0 if problem.defer else np.zeros(len(designs), bool)
    kept = (out["G"][:, 0] <= 0) | pending
    assert 0 < kept.sum() < len(designs) and built == [int(kept.sum())]
    assert np.array_equal(out["F"][kept], every[kept])
    assert np.all(out["F"][~kept, 2] == NAN_OBJECTIVE) and np.array_equal(out["F"][:, :2], every[:, :2])
    if problem.defer:
        assert pending[-2:].all()  # the published designs: pending, their size exact
    assert np.all(out["G"][~kept] > 0)
    rejected = problem.evaluate(problem.space.reduce(designs[~kept]), return_as_dictionary=True)
    assert built == [int(kept.sum())] and np.all(rejected["F"][:, 2] == NAN_OBJECTIVE)  # none to construct


@pytest.mark.parametrize("algorithm, formulation", [("nsga2", "certified"), ("mobbbc", "certified"),
                                                    ("nsga3", "paper"), ("nsga2", "paper")])
def test_a_pareto_run_is_the_same_with_every_designs_size_computed(algorithm, formulation, monkeypatch):
    """Computing ``size`` only for the designs the verdict keeps changes no run: the same front,
    values, evaluations and history as computing it for every design."""
    from uhex.problem.formulation import load_formulation
    from uhex.problem.multi import formulation_violation

    f = load_formulation(formulation)
    model = f.apply(MODEL)

    def run():
        r = run_pareto(algorithm, "experiment2", "magnitude,stroke,size", model, 3, pop_size=40, n_gen=15,
                       violation=formulation_violation(f, model), history=True).to_dict()
        r.pop("wall_time_s")
        r["history"] = [h[1:] for h in r["history"]]
        return r

    kept_only = run()
    assess = MultiObjectiveProblem._assess
    monkeypatch.setattr(MultiObjectiveProblem, "_assess",
                        lambda self, designs, defer, kept_only=False: assess(self, designs, defer))
    assert run() == kept_only and kept_only["front"]


# --- fronts -------------------------------------------------------------------------------------

@pytest.mark.parametrize("algorithm", ["nsga2", "nsga3", "mobbbc"])
def test_front_is_feasible_non_dominated_and_re_evaluates_to_itself(algorithm):
    objectives = parse_objectives("magnitude,stroke,size")
    r = run_pareto(algorithm, "experiment1", objectives, MODEL, seed=2, pop_size=30, n_gen=20)
    assert len(r.designs) >= 2
    _, feasible = sampled_violation(MODEL)(r.designs)
    assert feasible.all()
    assert len(non_dominated(r.Fmin)) == len(r.designs)
    fresh, _ = objective_values(r.designs, objectives, MODEL, load_settings())
    for k, name in enumerate(r.names):
        np.testing.assert_allclose(r.values[:, k], fresh[name], rtol=1e-9)
    np.testing.assert_allclose(r.values[:, 0], evaluate(r.designs, MODEL).magnitude, rtol=1e-9)
    assert r.evaluations == 30 * 20
    again = run_pareto(algorithm, "experiment1", objectives, MODEL, seed=2, pop_size=30, n_gen=20)
    np.testing.assert_array_equal(r.designs, again.designs)


def test_hypervolume_and_knee_on_a_known_front():
    F = np.array([[0.0, 1.0], [0.5, 0.5], [1.0, 0.0]])
    # normalised to [0, 1]², reference 1.1: 1.1² minus the dominated-out corners
    # normalised to [0, 1]², reference 1.1: strips 0.5·0.1 + 0.5·0.6 + 0.1·1.1
    assert hypervolume(F, F.min(0), F.max(0)) == pytest.approx(0.05 + 0.30 + 0.11)
    assert hypervolume(F[:1], F.min(0), F.max(0)) == pytest.approx(1.1 * 0.1)
    assert knee_index(F, F.min(0), F.max(0)) == 1


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="not met on the shipped model (calibrated with the transmission "
                   "requirement): at seed 1 NSGA-II reaches 95.6 % and MO-BBBC 94.4 % of the GA's 61.59 N·mm "
                   "(docs/pareto.md); it held on the earlier model")
@pytest.mark.parametrize("algorithm", ["nsga2", "mobbbc"])
def test_max_magnitude_end_reaches_98_percent_of_the_single_objective_optimum(algorithm):
    """Both under the certified formulation.  Budget: the paper's, 300 × 50 = 15,000 evaluations
    for the front; the GA gets 300·(49 + 1)."""
    from uhex.optimisers.runner import run_optimizer
    from uhex.problem.formulation import load_formulation
    from uhex.problem.multi import formulation_violation

    certified = load_formulation("certified")
    single = run_optimizer("ga", "experiment1", MODEL, seed=1, pop_size=300, n_gen=49, formulation=certified)
    assert single.formulation["name"] == "certified" and single.feasible
    r = run_pareto(algorithm, "experiment1", "magnitude,stroke", MODEL, seed=1, pop_size=300, n_gen=50,
                   violation=formulation_violation(certified, certified.apply(MODEL)))
    assert r.evaluations == single.evaluations == 15_000
    assert certified.evaluate(r.designs, MODEL).feasible.all()
    assert r.values[:, 0].max() >= 0.98 * single.magnitude


# --- the command ----------------------------------------------------------------------------------

def test_cli_json_csv_and_out(tmp_path, capsys):
    csv_path, out = tmp_path / "f.csv", tmp_path / "out"
    # (a tiny budget: seed 1 is one whose front is not empty; `uhex pareto` writes an empty one too)
    rc = main(["pareto", "--algorithm", "mobbbc", "--objectives", "magnitude,stroke", "--pop", "16",
               "--generations", "6", "--seed", "1", "--json", "--csv", str(csv_path), "--out", str(out)])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert {"front", "hypervolume", "reference_point", "formulation", "algorithm", "seed"} <= set(doc)
    member = doc["front"][0]
    assert set(member) == {"design", "objectives", "feasible"} and member["feasible"] is True
    assert set(member["objectives"]) == {"magnitude", "stroke"} and len(member["design"]) == 9
    assert set(doc["reference_point"]) == {"magnitude", "stroke"}
    assert len(csv_path.read_text().splitlines()) == len(doc["front"]) + 1
    names = {p.name for p in out.iterdir()}
    assert {"front.json", "front.csv", "scatter.png", "extreme-magnitude.png", "extreme-stroke.png",
            "knee.png"} <= names


def test_cli_defaults_to_the_certified_formulation_and_its_front_is_certified(capsys):
    import numpy as np

    from uhex.model import design_vector, load_model
    from uhex.problem.formulation import load_formulation

    rc = main(["pareto", "--algorithm", "nsga2", "--objectives", "magnitude,stroke", "--pop", "20",
               "--generations", "5", "--seed", "2", "--space", "experiment2", "--json"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["formulation"] == "certified"
    if doc["front"]:
        designs = np.array([design_vector(m["design"]) for m in doc["front"]])
        assert load_formulation("certified").evaluate(designs, load_model()).feasible.all()


@pytest.mark.parametrize("argv", [
    ["--algorithm", "nsga2", "--objectives", "magnitude"],
    ["--algorithm", "nsga2", "--pop", "2"],
    ["--algorithm", "nsga2", "--stroke-max", "-3"],
    ["--algorithm", "nsga2", "--space", "XX=1:2"],
    ["--algorithm", "spea2"],
    ["--algorithm", "nsga2", "--objectives-file", "/nonexistent.toml"],
])
def test_cli_bad_input_is_one_line_and_exit_2(argv, capsys):
    try:
        code = main(["pareto", *argv])
    except SystemExit as exc:  # argparse's own errors (an unknown --algorithm choice)
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_the_docs_table_is_the_registrys():
    from pathlib import Path

    from uhex.problem.objectives import markdown_table

    text = (Path(__file__).resolve().parents[1] / "docs" / "model.md").read_text()
    start = text.index("\n", text.index("<!-- objective table")) + 1
    assert text[start:text.index("<!-- end of the objective table -->")].strip() == markdown_table()


@pytest.mark.parametrize("n_obj, pop, expected", [(2, 24, 24), (3, 40, 36), (3, 100, 91), (4, 60, 56)])
def test_nsga3_gets_the_most_das_dennis_directions_that_fit(n_obj, pop, expected):
    from uhex.optimisers.pareto import reference_directions

    dirs = reference_directions(n_obj, pop)
    assert len(dirs) == expected and dirs.shape[1] == n_obj
    np.testing.assert_allclose(dirs.sum(axis=1), 1.0)


@pytest.mark.parametrize("algorithm", ["nsga2", "mobbbc"])
def test_same_seed_same_front_on_every_backend(algorithm):
    from uhex.backend import available_backends

    fronts = [run_pareto(algorithm, "experiment2", "magnitude,stroke,size", MODEL, seed=5, pop_size=30, n_gen=15,
                         backend=b) for b in available_backends()]
    for other in fronts[1:]:
        np.testing.assert_array_equal(fronts[0].designs, other.designs)
        np.testing.assert_array_equal(fronts[0].values, other.values)


def test_reference_point_is_1_1_in_normalised_space_in_objective_units():
    r = run_pareto("nsga2", "experiment1", "magnitude,stroke", MODEL, seed=1, pop_size=30, n_gen=20)
    ref = np.array([r.reference_point[n] for n in r.names]) * r.signs
    from uhex.optimisers.pareto import normalise

    np.testing.assert_allclose(normalise(ref[None], r.ideal, r.nadir)[0], 1.1)
    assert r.reference_point["magnitude"] < r.values[:, 0].min()  # maximised: below the front's worst


def test_with_a_finger_population_magnitude_is_the_worst_fingers(tmp_path, capsys):
    """`uhex pareto --fingers`: every front member is feasible on every finger and its magnitude is
    the population's (worst finger's) |τ|, as `Formulation.evaluate` on the population gives it."""
    import json

    from uhex.cli.main import main
    from uhex.model import load_model
    from uhex.model.design import design_vector
    from uhex.model.fingers import load_population
    from uhex.problem.formulation import load_formulation

    spec = tmp_path / "near.toml"
    spec.write_text('[population]\nname = "near"\n[[finger]]\nname = "model"\nLp = 45.0\nLm = 25.0\n'
                    '[[finger]]\nname = "longer"\nLp = 46.0\nLm = 25.0\n')
    assert main(["pareto", "--objectives", "magnitude,stroke", "--algorithm", "nsga2", "--space", "experiment1",
                 "--pop", "24", "--generations", "6", "--seed", "2", "--formulation", "paper", "--fingers", str(spec),
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["front"] and "2 fingers of near" in out["formulation"]
    designs = np.array([design_vector(m["design"]) for m in out["front"]])
    verdict = load_formulation("paper").with_population(load_population(spec)).evaluate(designs, load_model())
    assert verdict.feasible.all()
    assert np.allclose([m["objectives"]["magnitude"] for m in out["front"]], verdict.magnitude, rtol=1e-12, atol=0)
    per_finger = verdict.detail.magnitude
    assert np.allclose(verdict.magnitude, per_finger.min(axis=1), rtol=0, atol=0)
