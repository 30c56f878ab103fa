"""The workbench without a browser: the pure state → readouts/maps/geometry modules, the optimiser
job, the store loaders, the Bokeh page's callbacks, and `uhex app`'s refusals."""
from __future__ import annotations

import json
from dataclasses import replace
import socket
import subprocess
import sys

import numpy as np
import pytest

from uhex import evaluate
from uhex.app import state as st
from uhex.app.designs import best_of_study, csv_rows, study_names, study_runs
from uhex.app.geometry import geometry
from uhex.app.maps import pose_maps
from uhex.app.optimiser import OptimiserJob
from uhex.app.readouts import readouts
from uhex.app.workbench import compute
from uhex.cli.main import main
from uhex.errors import UhexError
from uhex.export import linkage_coordinates
from uhex.model import load_model
from uhex.model.design import PUBLISHED, VARIABLES, design_vector
from uhex.model.sweep import sweep_poses
from uhex.optimisers.runner import run_optimizer
from uhex.problem.formulation import load_formulation
from uhex.problem.objectives import REGISTRY, ObjectiveSettings, objective_values
from uhex.study.store import ResultStore

MODEL = load_model()
BRUTE = design_vector(PUBLISHED["brute_force"][0])
#: Infeasible under paper: GH and BC at their lower bounds (the sliders leave their windows).
INFEASIBLE = design_vector({**PUBLISHED["brute_force"][0], "GH": 64.0, "BC": 40.0})
#: Sampled-feasible but not certified: μ_G drops below the certified μ_min at the open pose.
NOT_CERTIFIED = design_vector({**PUBLISHED["brute_force"][0], "BC": 57.0})


def _cli_json(capsys, design, formulation) -> dict:
    tokens = [f"{k}={float(v)!r}" for k, v in zip(VARIABLES, design)]
    assert main(["evaluate", "--design", *tokens, "--formulation", formulation, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("design", [BRUTE, INFEASIBLE], ids=["feasible", "infeasible"])
def test_readouts_equal_uhex_evaluate(capsys, design):
    """Paper: verdict, first failing check and pose, torques, |τ|, stroke as `uhex evaluate --json` prints them."""
    r = readouts(design, load_formulation("paper"), MODEL)
    cli = _cli_json(capsys, design, "paper")
    assert r.feasible == cli["feasible"] and r.violation == cli["violation"]
    assert (r.magnitude, r.tau_mcp, r.tau_pip, r.stroke) == (cli["magnitude"], cli["tau_mcp"], cli["tau_pip"],
                                                              cli["stroke"])
    if cli["feasible"]:
        assert r.failing is None and r.where_deg is None and r.verdict == "feasible"
    else:
        labels = {"closed": "loop closure", "sliders": "slider travel", "torque_ratio": "torque ratio"}
        assert r.failing == ", ".join(labels[k] for k, ok in cli["checks"].items() if not ok)
        assert list(r.where_deg) == cli["first_failure_pose_deg"]


def test_readouts_certified_equal_the_certificate():
    f = load_formulation("certified")
    for design in (BRUTE, NOT_CERTIFIED):
        r = readouts(design, f, MODEL)
        cert = f.evaluate(design[None, :], MODEL).detail.row(0)
        assert r.feasible == cert["certified"] and r.magnitude == cert["magnitude"]
        if cert["certified"]:
            assert r.verdict == "certified" and r.failing is None
        else:
            assert r.failing == cert["failing"] and list(r.where_deg) == cert["pose_deg"]
            assert r.verdict.startswith(f"NOT CERTIFIED: {cert['failing']}")
    assert not readouts(NOT_CERTIFIED, f, MODEL).feasible  # the example is what it claims
    assert readouts(NOT_CERTIFIED, load_formulation("paper"), MODEL).feasible


def test_size_and_torques_are_the_objectives():
    f = load_formulation("certified")
    model = f.apply(MODEL)
    values, ev = objective_values(INFEASIBLE[None, :], REGISTRY, model, ObjectiveSettings())
    r = readouts(INFEASIBLE, f, MODEL)
    assert r.size == values["size"][0] and r.stroke == values["stroke"][0] and r.tau_pip == ev.tau_pip[0]
    direct = evaluate(INFEASIBLE, model)
    assert r.tau_mcp == direct.tau_mcp[0]


def test_maps_agree_with_the_evaluation():
    """τ at the closed pose is the evaluation's; the paper's first failing sweep pose lies in the failing region."""
    paper = load_formulation("paper")
    for design in (BRUTE, INFEASIBLE):
        m = pose_maps(design, paper, MODEL)
        ev = evaluate(design, paper.apply(MODEL))
        assert m.values["tau_mcp"][-1, -1] == pytest.approx(ev.tau_mcp[0], rel=1e-12)
        assert m.values["tau_pip"][-1, -1] == pytest.approx(ev.tau_pip[0], rel=1e-12)
        if ev.feasible[0]:
            on_sweep = np.degrees(sweep_poses(MODEL))
            rows = [np.flatnonzero(np.isclose(m.q_pip, q[1]))[0] for q in on_sweep]
            cols = [np.flatnonzero(np.isclose(m.q_mcp, q[0]))[0] for q in on_sweep]
            assert not m.failing[rows, cols].any()
        else:
            q = np.degrees(sweep_poses(MODEL)[ev.first_failure[0]])
            i, j = np.flatnonzero(np.isclose(m.q_pip, q[1]))[0], np.flatnonzero(np.isclose(m.q_mcp, q[0]))[0]
            assert m.failing[i, j]
            assert 0 < m.failing.mean() < 1 and any(m.boundaries.values())


def test_certified_maps_mark_the_transmission_failure():
    f = load_formulation("certified")
    m = pose_maps(NOT_CERTIFIED, f, MODEL)
    assert m.fails["mu_G"][0, 0] and m.values["mu_G"][0, 0] < f.mu_min_deg
    assert "mu_G" not in pose_maps(NOT_CERTIFIED, load_formulation("paper"), MODEL).fails


def test_geometry_is_the_exported_linkage():
    g = geometry(BRUTE, MODEL, (30.0, 40.0))
    pts = linkage_coordinates(BRUTE, MODEL, [(30.0, 40.0)]).at(0)
    for name, x, y in zip(g.joints["name"], g.joints["x"], g.joints["y"]):
        assert (x, y) == tuple(pts[name])
    assert g.closed and not g.note and len(g.links["name"]) == 9
    opened = geometry(design_vector({**PUBLISHED["brute_force"][0], "FG": 30.0}), MODEL, (40.0, 45.0))
    assert not opened.closed and "does not close" in opened.note and len(opened.links["name"]) < 9


@pytest.mark.parametrize("name, text, reason", [
    ("GH", "abc", "GH: 'abc' is not a number"),
    ("GH", "nan", "is not a finite number"),
    ("GH", "120", "outside design space experiment2's bounds 64–100 mm"),
    ("BC", "-3", "positive"),
    ("XX", "3", "unknown link"),
])
def test_bad_lengths_are_refused_with_the_reason(name, text, reason):
    s = st.initial_state(MODEL)
    with pytest.raises(st.InputError, match=reason.replace("(", r"\(")):
        st.set_length(s, name, text)


def test_other_bad_input_is_refused():
    s = st.initial_state(MODEL)
    one = st.set_space(s, "experiment1")
    with pytest.raises(st.InputError, match="BK is fixed at 35 mm in design space experiment1"):
        st.set_length(one, "BK", "40")
    for bad, call in (("not a finger's phalanx length", lambda: st.set_finger(s, "Lp", "0.5")),
                      ("outside the motion 0–90°", lambda: st.set_pose(s, MODEL, 10, 95)),
                      ("unknown formulation", lambda: st.set_formulation(s, "nope")),
                      ("unknown design space", lambda: st.set_space(s, "nope"))):
        with pytest.raises(st.InputError, match=bad):
            call()
    assert st.set_length(s, "GH", " 90 ").length("GH") == 90.0


def test_a_space_change_moves_the_design_into_it():
    s = st.set_design(st.initial_state(MODEL), design_vector(PUBLISHED["evolutionary"][0]))
    assert st.outside_space(s) == []
    one = st.set_space(s, "experiment1")
    assert (one.length("BK"), one.length("CI"), one.length("EJ")) == (35.0, 16.0, 37.0)
    assert one.length("GH") == 91.37 and st.outside_space(one) == []
    far = st.set_design(s, design_vector({**PUBLISHED["brute_force"][0], "GH": 120.0}))
    assert st.outside_space(far) == ["GH=120 (bounds 64–100)"]
    assert compute(far, MODEL).warnings


def test_finger_changes_the_judged_model():
    s = st.set_finger(st.set_formulation(st.initial_state(MODEL), "paper"), "Lp", "50")
    v = compute(s, MODEL)
    assert v.model.Lp == 50.0
    expect = evaluate(BRUTE, load_formulation("paper").apply(MODEL.replace(Lp=50.0)))
    assert v.readouts.magnitude == expect.magnitude[0]


def test_optimiser_job_equals_the_runner_and_cancels():
    job = OptimiserJob("ga", "experiment1", MODEL, "paper", 3, 10, 3).start()
    p = job.wait(120)
    ref = run_optimizer("ga", "experiment1", MODEL, 3, pop_size=10, n_gen=3, formulation="paper")
    assert p.status == "done" and p.done == p.total == 4 and job.result.best_design == ref.best_design
    assert p.best_design == tuple(design_vector(ref.best_design)) and p.improvements >= 1
    slow = OptimiserJob("ga", "experiment1", MODEL, "paper", 3, 10, 100_000).start()
    slow.cancel()
    p = slow.wait(60)
    assert p.status == "cancelled" and p.done < p.total and "cancelled after" in p.message
    with pytest.raises(UhexError, match="not offered here"):
        OptimiserJob("bruteforce", "experiment1", MODEL, "paper", 0, 10, 3)
    with pytest.raises(UhexError, match="population size"):
        OptimiserJob("ga", "experiment1", MODEL, "paper", 0, 1, 3)


def tiny_store(path) -> dict:
    """A results store with one real GA run (study 'tiny'); returns the run's best design."""
    result = run_optimizer("ga", "experiment1", MODEL, 5, pop_size=8, n_gen=2, formulation="paper")
    with ResultStore(path) as store:
        store.register_study("tiny", 5, "full", {"experiments": []}, "# model", "hash0")
        store.put_run("tiny", "experiment1", "GA", 0, result)
    return result.best_design


def test_designs_from_the_store_and_a_csv(tmp_path):
    best = tiny_store(tmp_path / "r.sqlite")
    assert study_names(tmp_path / "r.sqlite") == ["tiny"]
    (run,) = study_runs(tmp_path / "r.sqlite", "tiny")
    assert list(run.design9) == list(design_vector(best)) and "GA/0" in run.label
    assert best_of_study(tmp_path / "r.sqlite", "tiny").run_id == run.run_id
    with pytest.raises(UhexError, match="no results store"):
        study_names(tmp_path / "missing.sqlite")
    (tmp_path / "d.csv").write_text("BC,CD,DE,EF,FG,GH\n58,10,15,51,56,100\n")
    assert list(csv_rows(tmp_path / "d.csv")[0]) == list(BRUTE)
    with pytest.raises(UhexError, match="unknown column"):
        (tmp_path / "bad.csv").write_text("XX\n1\n")
        csv_rows(tmp_path / "bad.csv")


def test_page_callbacks_refuse_bad_input_and_export():
    """The Bokeh layer without a browser: a field's bad value is shown, not raised; export fills the download."""
    from bokeh.document import Document

    from uhex.app.page import Page

    page = Page(Document(), MODEL)
    before = page.view
    page.fields["GH"].value = "abc"
    assert "refused: GH: &#x27;abc&#x27; is not a number" in page.message.text and page.view is before
    page.fields["GH"].value = "90"
    assert page.state.length("GH") == 90.0 and page.message.text == ""
    assert page.numbers.data["value"][0] == page.view.readouts.magnitude
    assert page.view.readouts.feasible is None  # certified: the verdict follows on the next tick
    page._judge(page.view, 0.0)
    design = page.state.design9
    assert page.view.readouts == readouts(design, load_formulation("certified"), MODEL)
    assert page.numbers.data["value"][-1] == page.view.readouts.feasible is not None
    page.export.format.value = "dxf"
    page.export.poses.value = "open,30:40"
    page.export.button._trigger_event(_click(page.export.button))
    assert page.export.file.data["filename"] == ["uhex-linkage.dxf"] and "LINE" in page.export.file.data["text"][0]
    page.export.poses.value = "open,99:99"
    page.export.button._trigger_event(_click(page.export.button))
    assert "refused:" in page.message.text


def _click(button):
    from bokeh.events import ButtonClick

    return ButtonClick(button)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_cli_refuses_bad_options(tmp_path, capsys):
    """One line on stderr and exit status 2, before anything is served."""
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        for args, reason in (([f"--port={port}"], f"port {port} on 127.0.0.1 is in use"),
                             (["--port", "0"], "--port must be 1–65535"),
                             (["--port", str(_free_port()), "--db", str(tmp_path / "none.sqlite")], "no results store"),
                             (["--port", str(_free_port()), "--model", str(tmp_path / "m.toml")], "cannot read model")):
            assert main(["app", *args]) == 2, args
            out = capsys.readouterr()
            assert out.out == "" and out.err.count("\n") == 1 and reason in out.err
        # the installed command too: no traceback
        out = subprocess.run([sys.executable, "-m", "uhex.cli.main", "app", "--port", str(port)], capture_output=True,
                             text=True, timeout=120)
        assert out.returncode == 2 and out.stdout == "" and out.stderr == (
            f"uhex: error: port {port} on 127.0.0.1 is in use; choose another with --port\n")


def test_finger_population_choices_judge_on_that_finger_or_on_all(capsys):
    """A named finger is the model with its lengths; 'all fingers' gives `uhex evaluate --fingers`'s verdict."""
    from bokeh.document import Document

    from uhex.app.finger import ALL_FINGERS, choose_finger, finger_choices
    from uhex.app.page import Page
    from uhex.model.fingers import load_population

    population = load_population("default")
    choices = finger_choices(population)
    assert choices[0] == "model" and choices[-1] == ALL_FINGERS and len(choices) == len(population) + 2
    state = st.initial_state(MODEL)
    small = population.fingers[0]
    one = choose_finger(state, small.name, MODEL, population)
    assert (one.finger.Lp, one.finger.Lm, one.population) == (small.Lp, small.Lm, None)
    f = load_formulation("paper")
    assert readouts(one.design9, f, MODEL.replace(Lp=small.Lp, Lm=small.Lm)) == compute(
        replace(one, formulation="paper"), MODEL).readouts
    every = replace(choose_finger(state, ALL_FINGERS, MODEL, population), formulation="paper")
    r = compute(every, MODEL).readouts
    tokens = [f"{k}={float(v)!r}" for k, v in zip(VARIABLES, BRUTE)]
    assert main(["evaluate", "--design", *tokens, "--formulation", "paper", "--fingers", "default", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert (r.feasible, r.magnitude, r.violation) == (cli["feasible"], cli["magnitude"], cli["violation"])
    assert r.feasible is False and r.failing.startswith("finger ")   # the shipped windows fit the 45 mm finger only
    with pytest.raises(st.InputError, match="unknown finger 'nonesuch'"):
        choose_finger(state, "nonesuch", MODEL, population)
    page = Page(Document(), MODEL, population=population)
    page.finger.value = ALL_FINGERS
    assert page.state.population is population and page.message.text == ""
    page.finger.value = "nonesuch"
    assert "refused: unknown finger" in page.message.text
