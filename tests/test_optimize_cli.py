"""`uhex optimize`, in process (uhex.cli.main.main) with captured output."""
from __future__ import annotations

import json

import pytest

from uhex.cli.main import main
from uhex.model import VARIABLES

SMALL = ["--pop", "20", "--generations", "3"]
KEYS = {"best_design", "magnitude", "feasible", "evaluations", "generations", "convergence_generation",
        "convergence_time_s", "wall_time_s", "history"}


def run_cli(capsys, *argv):
    try:
        rc = main(["optimize", *argv])
    except SystemExit as exc:  # argparse's own usage errors
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def test_json_has_the_run_record(capsys):
    rc, out, err = run_cli(capsys, "--algorithm", "ga", "--space", "experiment1", "--seed", "3", *SMALL, "--json")
    assert rc == 0 and err == ""
    d = json.loads(out)
    assert KEYS <= set(d)
    assert list(d["best_design"]) == list(VARIABLES) and all(isinstance(v, float) for v in d["best_design"].values())
    assert d["evaluations"] == 20 * 4 and d["generations"] == 4 == len(d["history"])
    assert d["algorithm"] == "ga" and d["seed"] == 3 and d["params"]["mutation_prob"] == 0.2
    if d["feasible"]:   # the record's magnitude is the numpy reference path's; history the kernel's (~1e-12)
        assert d["magnitude"] == pytest.approx(d["history"][-1], rel=1e-12)


def test_same_seed_same_json(capsys):
    args = ("--algorithm", "bbbc", "--space", "experiment2", "--seed", "7", *SMALL, "--json")
    runs = []
    for _ in range(2):
        rc, out, _ = run_cli(capsys, *args)
        d = json.loads(out)
        for k in ("wall_time_s", "convergence_time_s", "history_time_s"):
            d.pop(k)
        runs.append(d)
    assert runs[0] == runs[1]


def test_text_report(capsys):
    rc, out, err = run_cli(capsys, "--algorithm", "bbbc", "--crunch", "center_of_mass", "--elitism",
                           "--alpha", "0.8", *SMALL, "--seed", "1")
    assert rc == 0
    for word in ("best design", "magnitude", "feasible", "evaluations", "convergence", "wall time", *VARIABLES):
        assert word in out
    assert "fixed" in out  # BK, CI, EJ in experiment 1


@pytest.mark.parametrize("algorithm", ["de", "cmaes", "pso"])
def test_baselines(capsys, algorithm):
    rc, out, _ = run_cli(capsys, "--algorithm", algorithm, "--space", "experiment2", *SMALL, "--json")
    assert rc == 0 and json.loads(out)["evaluations"] >= 80


def test_ga_options_and_inline_space(capsys):
    rc, out, _ = run_cli(capsys, "--algorithm", "ga", "--space", "BC=38:60,GH=64:100,CI=12", *SMALL,
                         "--mutation-prob", "0.5", "--eta", "15", "--alpha", "0.25", "--json")
    d = json.loads(out)
    assert rc == 0 and d["variables"] == ["BC", "GH"] and d["best_design"]["CI"] == 12.0
    assert (d["params"]["mutation_prob"], d["params"]["eta"], d["params"]["alpha"]) == (0.5, 15.0, 0.25)


def test_space_from_a_toml_file(capsys, tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('[narrow]\nbounds = { GH = [80, 100], FG = [40, 56] }\n')
    rc, out, _ = run_cli(capsys, "--algorithm", "ga", "--space", str(f), *SMALL, "--json")
    assert rc == 0 and json.loads(out)["space"] == "narrow"


def test_bruteforce(capsys):
    pytest.importorskip("uhex.optimisers.bruteforce")
    rc, out, err = run_cli(capsys, "--algorithm", "bruteforce", "--space", "BC=38:60,GH=64:100", "--step", "11",
                           "--json")
    assert rc == 0
    assert json.loads(out)["evaluations"] == 12


def _bad_toml(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[x\nbounds = {")
    return str(f)


@pytest.mark.parametrize("argv", [
    ["--algorithm", "annealing"],
    ["--algorithm", "ga", "--space", "experiment9"],
    ["--algorithm", "ga", "--space", "BC=60:38"],
    ["--algorithm", "ga", "--space", "BAD_TOML"],
    ["--algorithm", "ga", "--space", "missing-file.toml"],
    ["--algorithm", "ga", "--pop", "0"],
    ["--algorithm", "ga", "--pop", "-5"],
    ["--algorithm", "ga", "--generations", "0"],
    ["--algorithm", "bbbc", "--generations", "-1"],
    ["--algorithm", "ga", "--pop", "many"],
    ["--algorithm", "ga", "--mutation-prob", "1.5"],
    ["--algorithm", "ga", "--mutation-prob", "-0.1"],
    ["--algorithm", "ga", "--eta", "-2"],
    ["--algorithm", "bbbc", "--alpha", "0"],
    ["--algorithm", "bbbc", "--crunch", "median"],
    ["--algorithm", "bbbc", "--mutation-prob", "0.3"],
    ["--algorithm", "ga", "--elitism"],
    ["--algorithm", "ga", "--step", "4"],
    ["--algorithm", "bruteforce", "--pop", "10"],
    ["--algorithm", "bruteforce", "--step", "0"],
    ["--algorithm", "ga", "--seed", "-3"],
    ["--algorithm", "ga", "--model", "no-such-model.toml"],
])
def test_bad_input_is_one_line_and_exit_2(capsys, tmp_path, argv):
    argv = [_bad_toml(tmp_path) if a == "BAD_TOML" else a for a in argv]
    rc, out, err = run_cli(capsys, *argv)
    assert rc == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("uhex: error:"), err


# --- what --pop/--generations mean, what ran, the fixed lengths (issue 15) ---------------------

def test_the_fixed_lengths_are_named_on_stderr_before_the_run(capsys, monkeypatch):
    from uhex.optimisers.runner import PreparedRun
    from uhex.problem.spaces import describe_fixed, get_space

    seen = {}
    real_run = PreparedRun.run

    def spy(self, progress=None):
        seen["err"] = capsys.readouterr().err    # what was on stderr when the run started
        return real_run(self, progress)

    monkeypatch.setattr(PreparedRun, "run", spy)
    rc, out, err = run_cli(capsys, "--algorithm", "ga", "--space", "BC=38:60,GH=64:100", *SMALL)
    assert rc == 0 and err == ""
    lines = seen["err"].splitlines()
    assert lines == ["uhex: ga on custom: population 20, the initial population and 3 generations after it: "
                     "80 evaluations",
                     f"uhex: searching BC, GH; {describe_fixed(get_space('BC=38:60,GH=64:100'))}"]
    assert "CD=10" in lines[1] and "published brute-force design" in lines[1]
    assert "best design" in out and "fixed" in out


@pytest.mark.parametrize("algorithm, means, ran", [
    ("ga", "population 20, the initial population and 2 generations after it: 60 evaluations",
     lambda d: d["evaluations"] == 60 and d["generations"] == 3),
    ("bbbc", "population 20, 2 iterations: 40 evaluations",
     lambda d: d["evaluations"] == 40 and d["generations"] == 2),
    ("de", "an evaluation budget of 60 (the GA's for population 20 and 2 generations); population size 20",
     lambda d: d["history_evaluations"][-2] < 60 <= d["evaluations"]),
    ("cmaes", "an evaluation budget of 60 (the GA's for population 20 and 2 generations); initial sample size 20",
     lambda d: d["history_evaluations"][-2] < 60 <= d["evaluations"] and d["generations"] > 3),
    ("pso", "an evaluation budget of 60 (the GA's for population 20 and 2 generations); swarm size 20",
     lambda d: d["history_evaluations"][-2] < 60 <= d["evaluations"]),
    ("nsga2", "an evaluation budget of 60 (the GA's for population 20 and 2 generations); population size 20",
     lambda d: d["history_evaluations"][-2] < 60 <= d["evaluations"]),
])
def test_each_algorithm_says_what_its_budget_means_and_what_ran(capsys, algorithm, means, ran):
    argv = ("--algorithm", algorithm, "--space", "experiment2", "--pop", "20", "--generations", "2", "--seed", "4")
    rc, out, err = run_cli(capsys, *argv, "--json")
    assert rc == 0 and err == ""
    d = json.loads(out)
    assert d["budget"]["means"].startswith(means)
    assert d["budget"]["evaluations"] == 60 if algorithm != "bbbc" else d["budget"]["evaluations"] == 40
    assert ran(d) and len(d["history"]) == d["generations"]
    rc, out, err = run_cli(capsys, *argv)
    assert rc == 0
    assert err.splitlines()[0] == f"uhex: {algorithm} on experiment2: {d['budget']['means']}"
    assert out.splitlines()[0] == f"{algorithm} on experiment2 (seed 4): {d['budget']['means']}"
    evaluations = next(line for line in out.splitlines() if line.startswith("evaluations"))
    assert evaluations == (f"evaluations    {d['evaluations']:,} in {d['generations']:,} generations "
                           f"(planned {d['budget']['evaluations']:,})")


def test_one_generation_is_singular(capsys):
    rc, out, err = run_cli(capsys, "--algorithm", "bbbc", "--pop", "10", "--generations", "1")
    assert rc == 0
    assert "1 generations" not in out + err and "1 iterations" not in out + err
    assert "evaluations    10 in 1 generation (planned 10)" in out
    assert "population 10, 1 iteration: 10 evaluations" in err


def test_bruteforce_says_population_and_generations_do_not_apply(capsys):
    rc, out, err = run_cli(capsys, "--algorithm", "bruteforce", "--space", "BC=38:60,GH=64:100", "--step", "11")
    assert rc == 0
    assert "do not apply" in err.splitlines()[0] and "evaluations    12 in 1 generation" in out
    rc, out, _ = run_cli(capsys, "--algorithm", "bruteforce", "--space", "BC=38:60,GH=64:100", "--step", "11",
                         "--json")
    assert json.loads(out)["budget"]["evaluations"] is None


@pytest.mark.parametrize("argv", [
    ["--algorithm", "nsga2", "--alpha", "0.5"],
    ["--algorithm", "de", "--crunch", "best_fit"],
    ["--algorithm", "cmaes", "--step", "2"],
    ["--algorithm", "pso", "--pop", "1"],
])
def test_more_bad_input_exits_2_before_the_run_says_anything(capsys, argv):
    rc, out, err = run_cli(capsys, *argv)
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith("uhex: error:")


def test_bruteforce_names_the_fixed_lengths_on_stderr_when_the_search_starts(capsys, monkeypatch):
    import uhex.optimisers.bruteforce.run as bf_run
    from uhex.problem.spaces import describe_fixed, get_space

    seen = {}
    real = bf_run.execute.drive

    def spy(*args, **kwargs):
        seen["err"] = capsys.readouterr().err    # what was on stderr when the grid's evaluation began
        return real(*args, **kwargs)

    monkeypatch.setattr(bf_run.execute, "drive", spy)
    rc = main(["bruteforce", "--space", "BC=38:60,GH=64:100", "--step", "8", "--formulation", "paper"])
    out, _ = capsys.readouterr()
    assert rc == 0 and "best magnitude" in out
    assert seen["err"].splitlines() == [
        "uhex: brute force on custom, 15 grid points; searching BC, GH; "
        + describe_fixed(get_space("BC=38:60,GH=64:100"))]
