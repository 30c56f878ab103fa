"""`--fingers` on evaluate, optimize, bruteforce and draw; the robust optimum is certified on every finger."""
import json

import numpy as np
import pytest

from uhex.certify import certify
from uhex.cli.main import main
from uhex.model import design_vector, load_model
from uhex.model.fingers import load_population
from uhex.optimisers.runner import run_optimizer
from uhex.problem.formulation import load_formulation

from fingers_data import EXTREMES

BF = ["BC=58", "CD=10", "DE=15", "EF=51", "FG=56", "GH=100"]
FINGER_KEYS = {"Lp", "Lm", "feasible", "magnitude", "tau_mcp", "tau_pip", "failing"}


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def strict(text):
    def bad(name):
        raise ValueError(f"not strict JSON: {name}")
    return json.loads(text, parse_constant=bad)


def test_evaluate_json_keeps_todays_keys_and_adds_the_fingers(capsys):
    _, plain, _ = run(capsys, "evaluate", "--design", *BF, "--formulation", "paper", "--json")
    code, out, err = run(capsys, "evaluate", "--design", *BF, "--formulation", "paper", "--fingers", "default",
                         "--json")
    assert code == 0, err
    today, d = strict(plain), strict(out)
    assert set(today) <= set(d) and {"fingers", "population"} <= set(d)
    pop = load_population()
    assert len(d["fingers"]) == len(pop)
    for f, finger in zip(d["fingers"], pop.fingers):
        assert FINGER_KEYS <= set(f) and (f["Lp"], f["Lm"]) == (finger.Lp, finger.Lm)
        assert (f["failing"] is None) == f["feasible"]
    assert d["feasible"] == all(f["feasible"] for f in d["fingers"])
    assert d["magnitude"] == min(f["magnitude"] for f in d["fingers"])
    assert not d["feasible"] and today["feasible"]  # the published design fails the small fingers' sliders
    assert d["population"]["sha256"] == pop.digest()
    model_finger = next(f for f in d["fingers"] if f["name"] == "model finger")
    assert model_finger["magnitude"] == today["magnitude"] and model_finger["feasible"] == today["feasible"]


def test_evaluate_prints_a_table_per_finger(capsys):
    code, out, err = run(capsys, "evaluate", "--design", *BF, "--formulation", "paper", "--fingers", "default",
                         "--aggregate", "mean")
    assert code == 0, err
    for finger in load_population().fingers:
        assert finger.name in out
    assert "population   INFEASIBLE: feasible for 3 of 7 fingers; |tau| (mean)" in out
    assert "|tau|" in out and "tau_MCP" in out and "failing" in out


@pytest.mark.parametrize("argv, message", [
    (["--fingers", "/no/such.toml"], "cannot read finger population"),
    (["--aggregate", "worst"], "--aggregate applies to --fingers only"),
    (["--fingers", "default", "--aggregate", "p200"], "aggregate must be"),
])
def test_bad_finger_options_exit_2_with_one_line(capsys, argv, message):
    code, out, err = run(capsys, "evaluate", "--design", *BF, "--formulation", "paper", *argv)
    assert code == 2 and out == ""
    assert message in err and err.count("\n") == 1


def test_bad_file_exits_2(capsys, tmp_path):
    p = tmp_path / "f.toml"
    p.write_text("[[finger]]\nLp = 40\n")
    code, _, err = run(capsys, "optimize", "--algorithm", "ga", "--fingers", str(p), "--pop", "4", "--generations", "1")
    assert code == 2 and "finger 1.Lm must be a length" in err and err.count("\n") == 1


def test_draw_overlays_the_population(capsys, tmp_path):
    out_png = tmp_path / "pop.png"
    code, out, err = run(capsys, "draw", "--design", *BF, "--formulation", "paper", "--fingers", "default",
                         "--poses", "closed", "--out", str(out_png))
    assert code == 0, err
    assert out_png.stat().st_size > 10_000 and "feasible for 3 of 7 fingers" in out


def test_bruteforce_json_names_the_population(capsys):
    code, out, err = run(capsys, "bruteforce", "--space", "experiment2", "--step", "8", "--start", "0", "--stop", "500",
                         "--formulation", "paper", "--fingers", "default", "--json")
    assert code == 0, err
    d = strict(out)
    assert d["population"]["name"] == "adult-index" and "PopulationFigures" in d["evaluator"]




def test_optimize_json_records_the_population_and_its_optimum_is_certified_on_each_finger(capsys, tmp_path):
    p = tmp_path / "extremes.toml"
    p.write_text(EXTREMES)
    code, out, err = run(capsys, "optimize", "--algorithm", "ga", "--space", "experiment2", "--seed", "0",
                         "--pop", "60", "--generations", "15", "--fingers", str(p), "--json")
    assert code == 0, err
    d = strict(out)
    assert d["population"]["name"] == "extremes" and "2 fingers of extremes" in d["formulation"]
    assert d["feasible"], "the small budget found no design certified on both fingers"
    x, model = design_vector(d["best_design"])[None, :], load_model()
    form = load_formulation("certified")
    pop = load_population(p)
    magnitudes = []
    for f in range(len(pop)):
        res = certify(x, pop.model_for(form.apply(model), f), form.options())
        assert res.certified[0], pop.fingers[f].name
        magnitudes.append(res.magnitude[0])
    assert d["magnitude"] == pytest.approx(min(magnitudes), rel=1e-12)


@pytest.mark.slow
def test_robust_optimum_of_the_default_population_is_certified_on_every_finger():
    form = load_formulation("certified").with_population(load_population())
    r = run_optimizer("ga", "experiment2", seed=0, pop_size=100, n_gen=30, formulation=form)
    assert r.feasible and r.formulation["population"]["name"] == "adult-index"
    x, model = design_vector(r.best_design)[None, :], load_model()
    pop = form.population
    for f in range(len(pop)):
        assert certify(x, pop.model_for(form.apply(model), f), form.options()).certified[0]
    assert np.isfinite(r.magnitude)
