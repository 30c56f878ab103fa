"""Formulations as data (uhex.problem.formulation): the stored certified numbers, paper vs certified,
the optimisers and the commands under each (small populations: the certified check costs more)."""
import json

import numpy as np
import pytest

from certified_designs import (ARTEFACT_1154, ARTEFACT_1154_TOKENS, DEAD_POINT_DESIGNS, EARLIER_FORMULATIONS,
                               EARLIER_MODEL, EARLIER_MODEL_FILE)
from uhex.cli.main import main
from uhex.errors import UhexError
from uhex.model import design_vector, load_model
from uhex.model.design import published_designs
from uhex.optimisers.runner import run_optimizer
from uhex.problem.formulation import DEFAULT, derive_certified, load_formulation, shipped_formulations
from uhex.problem.problem import UHexProblem

MODEL = load_model()
BF = ["BC=58", "CD=10", "DE=15", "EF=51", "FG=56", "GH=100"]
#: Feasible on the shipped model's 10° sweep, not certified: with BC + CD 1 mm shorter than the
#: brute-force design's, μ_G drops below the certified μ_min at the open pose.
SAMPLED_ONLY = ["BC=57", *BF[1:]]
#: Issue 9's 1,154 N·mm artefact of a long DE run, on the earlier model (calibrated without a
#: transmission requirement): feasible on its 10° sweep, not certified.
EARLIER = ("--model", EARLIER_MODEL_FILE, "--formulation", f"{EARLIER_FORMULATIONS}:certified_direction")


def design(tokens):
    return design_vector(dict(t.split("=") for t in tokens))[None, :]


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.slow
def test_stored_certified_numbers_are_what_uhex_certify_windows_derives():
    stored = shipped_formulations()["certified"]
    derived = derive_certified(MODEL, stored)
    assert derived["certified"]
    assert list(stored.c1_limits) == pytest.approx(derived["c1_limits"], rel=1e-9, abs=1e-9)
    assert list(stored.c2_limits) == pytest.approx(derived["c2_limits"], rel=1e-9, abs=1e-9)
    assert stored.mu_min_deg == pytest.approx(derived["mu_min_deg"], rel=1e-9)


def test_published_designs_are_certified_at_their_magnitudes():
    v = load_formulation("certified").evaluate(published_designs(), MODEL)
    assert v.feasible.all() and (v.violation == 0).all()
    assert v.magnitude.round(2).tolist() == [31.53, 56.86]


def test_the_artefact_is_feasible_under_paper_and_not_under_certified():
    artefact = design_vector(ARTEFACT_1154)[None, :]
    paper = load_formulation("paper").evaluate(artefact, EARLIER_MODEL)
    cert = load_formulation(f"{EARLIER_FORMULATIONS}:certified_direction").evaluate(artefact, EARLIER_MODEL)
    assert paper.feasible[0] and paper.magnitude[0] == pytest.approx(1154.18, abs=0.01)
    assert not cert.feasible[0] and cert.violation[0] > 0
    assert cert.detail.row(0)["failing"].startswith("transmission")
    # A 2° sweep rejects the artefact under paper too (issue 9).
    assert not load_formulation("paper", 2).evaluate(artefact, EARLIER_MODEL).feasible[0]
    # On the shipped model: sampled-feasible, not certified, by the transmission constraint.
    paper = load_formulation("paper").evaluate(design(SAMPLED_ONLY), MODEL)
    cert = load_formulation("certified").evaluate(design(SAMPLED_ONLY), MODEL)
    assert paper.feasible[0] and not cert.feasible[0] and cert.violation[0] > 0
    assert cert.detail.row(0)["failing"] == "transmission_G"


def test_apply_replaces_windows_and_sweep_step_only_where_given():
    paper, cert = load_formulation("paper"), load_formulation("certified")
    assert paper.apply(MODEL) == MODEL
    m = cert.apply(MODEL)
    assert m.c1_limits == cert.c1_limits and m.c2_limits == cert.c2_limits and m.sweep_step_deg == MODEL.sweep_step_deg
    assert m.replace(c1_limits=MODEL.c1_limits, c2_limits=MODEL.c2_limits) == MODEL
    assert load_formulation("paper", 5).apply(MODEL).sweep_step_deg == 5.0


def test_a_formulation_file_and_its_errors(tmp_path):
    f = tmp_path / "f.toml"
    f.write_text('[fine]\ncheck = "sampled"\nsweep_step_deg = 5\nc1_limits = [-1.0, 19.0]\n')
    fine = load_formulation(str(f))
    assert (fine.name, fine.sweep_step_deg, fine.c1_limits) == ("fine", 5.0, (-1.0, 19.0))
    assert load_formulation(f"{f}:fine") == fine
    for text, words in [('[a]\ncheck = "exact"\n', "check must be one of"),
                        ('[a]\ncheck = "sampled"\nmu_min_deg = 3\n', "certified\" only"),
                        ('[a]\ncheck = "sampled"\nc1_limits = [3, 1]\n', "low < high"),
                        ('[a]\ncheck = "sampled"\nwindow = 1\n', "unknown key"),
                        ('[a]\ncheck = "sampled"\n[b]\ncheck = "sampled"\n', "name one as")]:
        f.write_text(text)
        with pytest.raises(UhexError, match=words):
            load_formulation(str(f))
    with pytest.raises(UhexError, match="unknown formulation"):
        load_formulation("exact")


def test_the_problem_constraint_is_the_formulations_violation():
    x = design(SAMPLED_ONLY)[:, :6]
    out_paper = UHexProblem("experiment1", MODEL, formulation="paper").evaluate(x, return_as_dictionary=True)
    out_cert = UHexProblem("experiment1", MODEL, formulation="certified").evaluate(x, return_as_dictionary=True)
    assert out_paper["G"][0, 0] == 0.0 and out_cert["G"][0, 0] > 0.0
    assert out_paper["F"][0, 0] == out_cert["F"][0, 0]


def test_a_certified_run_returns_a_certified_design_and_records_its_formulation(monkeypatch):
    r = run_optimizer("ga", "experiment2", MODEL, 1, pop_size=30, n_gen=4, formulation="certified")
    assert r.params["formulation"] == "certified" and r.formulation["check"] == "certified"
    assert r.feasible
    d = design_vector(r.best_design)[None, :]
    assert load_formulation("certified").evaluate(d, MODEL).feasible[0]
    # The same seed on the numpy reference path (sampled check and enclosures) gives the same run.
    monkeypatch.setenv("UHEX_BACKEND", "numpy")
    again = run_optimizer("ga", "experiment2", MODEL, 1, pop_size=30, n_gen=4, formulation="certified")
    assert again.magnitude == r.magnitude and again.best_design == r.best_design
    assert [h is None for h in again.history] == [h is None for h in r.history]
    assert [h for h in again.history if h is not None] == pytest.approx([h for h in r.history if h is not None], rel=1e-9)
    monkeypatch.delenv("UHEX_BACKEND")
    assert run_optimizer("ga", "experiment2", MODEL, 1, pop_size=10, n_gen=1).params["formulation"] == "paper"


def test_certified_brute_force_is_the_sampled_top_list_certified_in_order():
    paper = run_optimizer("bruteforce", "experiment1", MODEL, 0, step=8.0, top_k=3, formulation="paper")
    cert = run_optimizer("bruteforce", "experiment1", MODEL, 0, step=8.0, top_k=3, formulation="certified")
    c = cert.certified_grid.certified
    assert c["complete"] and len(c["top_k"]) == 3 and c["candidates"] == 50
    designs = np.array([design_vector(t["design"]) for t in c["top_k"]])
    assert load_formulation("certified").evaluate(designs, MODEL).feasible.all()
    mags = [t["magnitude"] for t in c["top_k"]]
    assert mags == sorted(mags, reverse=True) and cert.magnitude == mags[0] <= paper.magnitude
    # Every sampled-feasible design ranked above the last certified one was checked and failed.
    ranks = [t["sampled_rank"] for t in c["top_k"]]
    assert c["checked"] >= ranks[-1]


def test_cli_defaults_to_certified_and_names_it(capsys):
    code, out, _ = run(capsys, "evaluate", "--design", *SAMPLED_ONLY, "--json")
    d = json.loads(out)
    assert code == 0 and DEFAULT == "certified"
    assert d["formulation"] == "certified" and d["feasible"] is False and d["sampled_feasible"] is True
    assert d["certificate"]["failing"] == "transmission_G" and d["certificate"]["pose_deg"] == [0.0, 0.0]
    assert d["transmission"]["G"]["sampled_min_deg"] < load_formulation("certified").mu_min_deg
    code, out, _ = run(capsys, "evaluate", "--design", *ARTEFACT_1154_TOKENS, *EARLIER, "--json")
    d = json.loads(out)
    assert d["feasible"] is False and d["certificate"]["failing"] == "transmission_G"
    assert d["transmission"]["G"]["sampled_min_deg"] < 1.0
    code, out, _ = run(capsys, "evaluate", "--design", *SAMPLED_ONLY, "--formulation", "paper", "--json")
    d = json.loads(out)
    assert d["formulation"] == "paper" and d["feasible"] is True and "certificate" not in d
    code, out, _ = run(capsys, "evaluate", "--design", *BF)
    assert out.startswith("formulation certified") and "verdict certified" in out and "certified ≥" in out


def test_cli_names_a_sign_reversal_with_the_cell_that_holds_it(capsys):
    tokens = [f"{k}={v!r}" for k, v in zip(("BC", "CD", "DE", "EF", "FG", "GH", "BK", "CI", "EJ"),
                                          DEAD_POINT_DESIGNS[0].tolist())]
    code, out, _ = run(capsys, "evaluate", "--design", *tokens, "--json")
    cert = json.loads(out)["certificate"]
    assert code == 0 and cert["failing"] == "torque_ratio" and cert["proven"] and cert["pose_deg"] is None
    code, out, _ = run(capsys, "evaluate", "--design", *tokens)
    c = cert["cell_deg"]
    assert (f"torque_ratio fails somewhere in the cell MCP {c[0]:.4g}–{c[1]:.4g}°, PIP {c[2]:.4g}–{c[3]:.4g}° "
            "(the torques reverse sign there") in out


def test_cli_model_prints_a_formulations_constants_under_todays_keys(capsys):
    code, out, _ = run(capsys, "model", "--formulation", "certified", "--json")
    d = json.loads(out)
    cert = load_formulation("certified")
    assert d["c1_limits"] == list(cert.c1_limits) and d["c2_limits"] == list(cert.c2_limits)
    assert d["formulation"]["name"] == "certified" and d["formulation"]["mu_min_deg"] == cert.mu_min_deg
    code, out, _ = run(capsys, "model", "--sweep-step", "5", "--json")
    assert json.loads(out)["sweep"]["step_deg"] == 5.0 and json.loads(out)["formulation"]["name"] == "paper"


@pytest.mark.parametrize("argv", [["--formulation", "exact"], ["--sweep-step", "0"], ["--sweep-step", "x"]])
def test_cli_bad_formulation_is_one_line_exit_2(capsys, argv):
    code, out, err = run(capsys, "evaluate", "--design", *BF, *argv)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1


def test_cli_optimize_and_bruteforce_name_the_formulation(capsys):
    code, out, _ = run(capsys, "optimize", "--algorithm", "ga", "--space", "experiment2", "--pop", "20",
                       "--generations", "2", "--json")
    d = json.loads(out)
    assert code == 0 and d["formulation"] == "certified" and d["params"]["formulation"] == "certified"
    code, out, _ = run(capsys, "bruteforce", "--step", "8", "--top-k", "2", "--json")
    d = json.loads(out)
    assert code == 0 and d["formulation"] == "certified" and d["top_k_size"] == 2
    assert d["sampled"]["magnitude"] >= d["magnitude"]
    code, out, _ = run(capsys, "bruteforce", "--step", "8", "--top-k", "2", "--formulation", "paper")
    assert "formulation paper: the paper's problem" in out
