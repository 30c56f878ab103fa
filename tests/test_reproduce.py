"""`uhex reproduce`: study definitions and seeds, resume after a kill at a random moment, the CLI."""
from __future__ import annotations

import json
import os
import random
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from interrupt import ctrl_c_reaches_the_child
from test_store import fake_result
from uhex.cli.main import main
from uhex.errors import UhexError
from uhex.study.definitions import load_study, run_seed, study_from_dict
from uhex.study.reproduce import reproduce

SMALL_STUDY = """
[study]
name = "killtest"
seed = 11

[defaults]
pop_size = 16
n_gen = 8

[algorithms.bruteforce]
step = 12.0

[[experiments]]
key = "e1"
title = "six"
space = "experiment1"
analysis = "methods"
groups = [
  { name = "BF", algorithm = "bruteforce", runs = 1, repeat = false },
  { name = "GA", algorithm = "ga", runs = 6 },
  { name = "BB-BC", algorithm = "bbbc", runs = 6 },
]

[[experiments]]
key = "e2"
title = "nine"
space = "experiment2"
analysis = "dvs"
compare_with = "e1"
groups = [
  { name = "GA", algorithm = "ga", runs = 6 },
  { name = "BB-BC", algorithm = "bbbc", runs = 6 },
]
"""

#: Columns that a run's seed decides (timings, ids and dates are left out).
DETERMINED = ("experiment", "group_name", "repetition", "algorithm", "seed", "definition", "space", "variables",
              "best_design", "magnitude", "feasible", "violation", "evaluations", "generations", "history",
              "history_violation", "convergence_generation")


def _rows(db: Path, study: str) -> list[tuple]:
    conn = sqlite3.connect(db)
    rows = conn.execute(f"SELECT {', '.join(DETERMINED)} FROM runs WHERE study = ? "
                        "ORDER BY experiment, group_name, repetition", (study,)).fetchall()
    conn.close()
    return rows


def _count(db: Path) -> int:
    try:
        conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=0.1)
        try:
            return conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        finally:
            conn.close()
    except sqlite3.Error:
        return 0


def _cli(*args) -> list[str]:
    return [sys.executable, "-m", "uhex.cli.main", *args]


# --- definitions and seeds ------------------------------------------------------------------

def test_shipped_study_is_the_papers():
    s = load_study()
    e1, e2, pre = s.experiment("experiment1"), s.experiment("experiment2"), s.experiment("preliminary")
    assert [(g.name, g.algorithm, g.runs) for g in e1.groups] == [("BF", "bruteforce", 1), ("GA", "ga", 20),
                                                                  ("BB-BC", "bbbc", 20)]
    assert e1.group("BF").params["step"] == 4.0 and e1.space.n_var == 6 and e2.space.n_var == 9
    assert all((g.pop_size, g.n_gen) == (300, 50) for g in e1.groups[1:] + e2.groups)
    assert e1.group("GA").params["mutation_prob"] == 0.2
    mutation = [g for g in pre.groups if g.test == "mutation"]
    assert sorted(g.params["mutation_prob"] for g in mutation) == [0.2, 0.4, 0.6]
    assert all(g.pop_size == 150 and g.runs == 10 for g in mutation)
    population = [(g.algorithm, g.pop_size) for g in pre.groups if g.test == "population"]
    assert sorted(population) == [("bbbc", 150), ("bbbc", 300), ("ga", 150), ("ga", 300)]
    # Experiments 1 and 2 run again under the certified formulation, with the same seeds.
    assert s.formulations == ["paper", "certified"]
    for key in ("experiment1", "experiment2"):
        paper, certified = s.experiment(key), s.experiment(f"{key}-certified")
        assert (paper.formulation, certified.formulation) == ("paper", "certified")
        assert [(g.name, g.settings) for g in paper.groups] == [(g.name, g.settings) for g in certified.groups]
    assert s.experiment("experiment2-certified").compare_with == "experiment1-certified"
    plan = s.plan()
    by_formulation = {f: [r.seed for r in plan if r.formulation == f] for f in s.formulations}
    assert len(by_formulation["paper"]) == len(set(by_formulation["paper"])) == 1 + 20 * 4 + 10 * 7
    assert set(by_formulation["certified"]) < set(by_formulation["paper"])
    assert len(by_formulation["certified"]) == 1 + 20 * 4
    assert all(r.definition()["formulation"] == r.formulation for r in plan)


def test_seeds_do_not_move_when_runs_are_added():
    base = {r.key: r.seed for r in load_study(runs=3).plan()}
    more = {r.key: r.seed for r in load_study(runs=5).plan()}
    assert all(more[k] == v for k, v in base.items()) and len(more) > len(base)
    assert ("experiment1", "BF", 1) not in more        # brute force stays at one run
    assert run_seed(1, "e", "g", "ga", {"pop_size": 300}, 0) == run_seed(1, "e", "g", "ga", {"pop_size": 300.0}, 0)
    assert run_seed(1, "e", "g", "ga", {}, 0) != run_seed(2, "e", "g", "ga", {}, 0)
    # A seed override is another study; so is the quick variant.
    assert load_study(seed=7).name == "akbas2024-seed7" and load_study(seed=20240).name == "akbas2024"
    q = load_study(quick=True)
    assert q.name == "akbas2024-quick" and q.experiment("experiment1").group("BF").params["step"] == 12.0
    assert all(g.runs == 3 for e in q.experiments for g in e.groups if g.repeat)


@pytest.mark.parametrize("change, message", [
    (lambda d: d["study"].pop("name"), "name"),
    (lambda d: d["experiments"][0]["groups"][0].update(algorithm="nope"), "algorithm must be one of"),
    (lambda d: d["experiments"][0].update(space="nowhere"), "unknown design space"),
    (lambda d: d["experiments"][1].update(compare_with="zz"), "compare_with"),
    (lambda d: d["experiments"][0]["groups"][1].update(runs=0), "runs must be at least 1"),
    (lambda d: d["experiments"][0]["groups"][1].update(colour="red"), "unknown key"),
])
def test_bad_study_definitions_are_user_errors(change, message):
    import tomllib

    doc = tomllib.loads(SMALL_STUDY)
    change(doc)
    with pytest.raises(UhexError, match=message):
        study_from_dict(doc)


def test_changed_definition_under_the_same_name_is_refused(tmp_path):
    import tomllib

    def runner(algorithm, space, model, seed, **kw):
        return fake_result(algorithm, seed)

    doc = tomllib.loads(SMALL_STUDY)
    reproduce(study_from_dict(doc, runs=1), out_dir=tmp_path, runner=runner, progress=False, report=False)
    doc["defaults"]["pop_size"] = 17
    with pytest.raises(UhexError, match="different"):
        reproduce(study_from_dict(doc, runs=1), out_dir=tmp_path, runner=runner, progress=False, report=False)


# --- kill at a random moment, resume --------------------------------------------------------

def _interrupt(cmd, db: Path, sig: int, rng: random.Random, after_runs: int, max_delay: float, env) -> str:
    """Start ``cmd``, wait until it stored ``after_runs`` runs, then send ``sig`` after a random delay."""
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         preexec_fn=ctrl_c_reaches_the_child)
    try:
        t0 = time.monotonic()
        while _count(db) < after_runs and p.poll() is None and time.monotonic() - t0 < 120:
            time.sleep(0.01)
        time.sleep(rng.uniform(0.0, max_delay))
        if p.poll() is not None:
            return "finished"
        p.send_signal(sig)
        p.wait(timeout=60)
        return "interrupted"
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


def test_kill_at_a_random_moment_then_resume_gives_the_same_runs(tmp_path):
    study_file = tmp_path / "small.toml"
    study_file.write_text(SMALL_STUDY)
    seed = random.randrange(2**32)
    rng = random.Random(seed)
    env = {**os.environ, "PYTHONHASHSEED": "0"}

    # The reference: the same study, uninterrupted, in one go (with two worker processes, so the
    # pool gives the same runs as the in-order path).
    ref_dir = tmp_path / "reference"
    reproduce(load_study(study_file), out_dir=ref_dir, progress=False, report=False, workers=2)
    reference = _rows(ref_dir / "results.sqlite", "killtest")
    assert len(reference) == 25

    out = tmp_path / "interrupted"
    db = out / "results.sqlite"
    cmd = _cli("reproduce", "--study", str(study_file), "--out", str(out), "--no-progress")
    what = [_interrupt(cmd, db, signal.SIGKILL, rng, 1, 1.0, env)]
    n_after_kill = _count(db)
    assert 1 <= n_after_kill <= 25
    what.append(_interrupt(cmd, db, signal.SIGINT, rng, n_after_kill + 1, 0.5, env))
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    got = _rows(db, "killtest")
    assert got == reference, f"random seed {seed}, {what}"
    assert (out / "report.html").exists()
    conn = sqlite3.connect(db)
    keys = conn.execute("SELECT experiment, group_name, repetition, COUNT(*) FROM runs GROUP BY 1, 2, 3").fetchall()
    conn.close()
    assert len(keys) == 25 and all(k[3] == 1 for k in keys)
    assert not list((out / "checkpoints").glob("*.ckpt"))


def test_sigint_exits_130_and_keeps_the_store(tmp_path):
    study_file = tmp_path / "small.toml"
    study_file.write_text(SMALL_STUDY)
    out = tmp_path / "out"
    p = subprocess.Popen(_cli("reproduce", "--study", str(study_file), "--out", str(out), "--no-progress"),
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         preexec_fn=ctrl_c_reaches_the_child)
    t0 = time.monotonic()
    while _count(out / "results.sqlite") < 2 and p.poll() is None and time.monotonic() - t0 < 120:
        time.sleep(0.01)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    if p.returncode == 0:
        pytest.skip("the study finished before the interrupt arrived")
    assert p.returncode == 130 and "resume" in err
    n = _count(out / "results.sqlite")
    assert 2 <= n < 25


# --- the CLI --------------------------------------------------------------------------------

def test_reproduce_quick_end_to_end_and_results(tmp_path, capsys):
    out = tmp_path / "q"
    r = subprocess.run(_cli("reproduce", "--quick", "--out", str(out)), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "report.html" in r.stdout and (out / "report.md").exists() and (out / "report.html").exists()
    md = (out / "report.md").read_text()
    assert "akbas2024-quick" in md and "## Hypotheses" in md
    # Run again: everything is stored, nothing runs (the runs, and every study section's runs).
    from uhex.study.sections import units

    study = load_study(quick=True)
    runs = len(study.plan())
    planned = runs + sum(len(units(s, study.seed)) for s in study.sections)
    assert study.sections and planned > runs
    assert main(["reproduce", "--quick", "--out", str(out), "--no-progress"]) == 0
    assert f"({planned} were stored, 0 ran now)" in capsys.readouterr().out
    # uhex results lists the study and its runs and exports CSV.
    db = str(out / "results.sqlite")
    assert main(["results", "--db", db]) == 0
    assert "akbas2024-quick" in capsys.readouterr().out
    assert main(["results", "--db", db, "--study", "akbas2024-quick"]) == 0
    listing = capsys.readouterr().out
    assert listing.count("\n") == runs + 1 and "bruteforce" in listing
    assert main(["results", "--db", db, "--study", "akbas2024-quick", "--csv", str(tmp_path / "r.csv")]) == 0
    assert f"{runs} runs written" in capsys.readouterr().out
    assert main(["results", "--db", db, "--json"]) == 0
    (entry,) = json.loads(capsys.readouterr().out)
    assert entry["runs"] == entry["planned"] == runs


@pytest.mark.parametrize("argv, message", [
    (["reproduce", "--runs", "0"], "--runs must be at least 1"),
    (["reproduce", "--seed", "x"], "--seed must be a whole number"),
    (["reproduce", "--study", "/nonexistent/study.toml"], "cannot read study file"),
    (["results", "--db", "/nonexistent/r.sqlite"], "no results store"),
])
def test_cli_bad_input_is_one_line_exit_2(argv, message, capsys, tmp_path):
    assert main(argv + (["--out", str(tmp_path)] if argv[0] == "reproduce" else [])) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and err.count("\n") == 0


WARM_STUDY = """
[study]
name = "warmtest"
seed = 3

[defaults]
pop_size = 12
n_gen = 3

[[experiments]]
key = "e1"
title = "six"
space = "experiment1"
analysis = "methods"
formulations = ["paper", "certified"]
groups = [
  { name = "GA", algorithm = "ga", runs = 2 },
]
"""


def test_the_certified_kernels_are_warmed_before_the_first_certified_run_and_only_then(tmp_path, monkeypatch):
    """No certified run's time includes compiling the certified check; a paper run does not pay for it."""
    import tomllib

    import uhex.certify
    from uhex.study import reproduce as rep

    events = []
    monkeypatch.setattr(rep, "_warm", set())
    monkeypatch.setattr(uhex.certify, "warm_up", lambda model=None: events.append("warm certified"))
    real_execute = rep.execute
    monkeypatch.setattr(rep, "execute", lambda run, *a, **k: (events.append(run.formulation),
                                                               real_execute(run, *a, **k))[1])
    reproduce(study_from_dict(tomllib.loads(WARM_STUDY)), out_dir=tmp_path, report=False)
    assert events.count("warm certified") == 1
    first_certified = events.index("certified")
    assert events.index("warm certified") == first_certified - 1
    assert events[:first_certified - 1] and set(events[:first_certified - 1]) == {"paper"}


def test_brute_force_runs_in_the_pool_give_the_in_order_runs(tmp_path):
    """With ``--workers 2`` the two small grids (paper and certified) are tasks of the pool, each
    with its checkpoint: the stored runs are those of the in-order path, and no checkpoint (nor
    its folder) is left behind."""
    import tomllib

    doc = tomllib.loads(WARM_STUDY)   # the same study with a 12-mm grid under each formulation
    doc["study"]["name"] = "gridtest"
    doc["algorithms"] = {"bruteforce": {"step": 12.0}}
    doc["experiments"][0]["groups"].insert(0, {"name": "BF", "algorithm": "bruteforce", "runs": 1, "repeat": False})
    study = study_from_dict(doc)
    assert sum(r.algorithm == "bruteforce" for r in study.plan()) == 2
    reproduce(study, out_dir=tmp_path / "pool", report=False, workers=2)
    reproduce(study, out_dir=tmp_path / "order", report=False)
    pooled = _rows(tmp_path / "pool" / "results.sqlite", "gridtest")
    assert len(pooled) == 6 and pooled == _rows(tmp_path / "order" / "results.sqlite", "gridtest")
    assert not (tmp_path / "pool" / "checkpoints").exists() and not (tmp_path / "order" / "checkpoints").exists()
