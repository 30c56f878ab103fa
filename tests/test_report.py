"""The report: built from a tiny study in a temp dir; every measured number traces to the store."""
from __future__ import annotations

import json
import re
import sqlite3

import numpy as np
import pytest
from scipy import stats as sps

from test_store import fake_result
from uhex.model import load_model, model_to_toml
from uhex.optimisers.checkpoint import model_fingerprint
from uhex.study.definitions import study_from_dict
from uhex.study.report import build_report
from uhex.study.store import ResultStore

TINY = {
    "study": {"name": "tiny", "seed": 5, "alpha": 0.05},
    "defaults": {"pop_size": 10, "n_gen": 6},
    "experiments": [
        {"key": "pre", "title": "Preliminary tests", "space": "experiment2", "analysis": "preliminary", "groups": [
            {"name": "GA PoM 0.2", "algorithm": "ga", "runs": 3, "params": {"mutation_prob": 0.2}, "test": "mutation"},
            {"name": "GA PoM 0.6", "algorithm": "ga", "runs": 3, "params": {"mutation_prob": 0.6}, "test": "mutation"},
            {"name": "GA P5", "algorithm": "ga", "runs": 3, "pop_size": 5, "test": "population"},
            {"name": "GA P10", "algorithm": "ga", "runs": 3, "pop_size": 10, "test": "population"}]},
        {"key": "e1", "title": "Experiment 1: six", "space": "experiment1", "analysis": "methods",
         "formulations": ["paper", "certified"], "groups": [
            {"name": "BF", "algorithm": "bruteforce", "runs": 1, "repeat": False, "params": {"step": 12.0}},
            {"name": "GA", "algorithm": "ga", "runs": 4},
            {"name": "BB-BC", "algorithm": "bbbc", "runs": 4}]},
        {"key": "e2", "title": "Experiment 2: nine", "space": "experiment2", "analysis": "dvs", "compare_with": "e1",
         "formulations": ["paper", "certified"], "groups": [{"name": "GA", "algorithm": "ga", "runs": 4}, {"name": "BB-BC", "algorithm": "bbbc", "runs": 4}]},
    ],
}


def make_store(path, ec_better: bool = True, seed: int = 0):
    """A store holding the tiny study, with fake runs; EC above (or below) the BF magnitude."""
    study = study_from_dict(TINY)
    model = load_model()
    rng = np.random.default_rng(seed)
    with ResultStore(path) as store:
        store.register_study(study.name, study.seed, study.variant, study.as_dict(), model_to_toml(model),
                             model_fingerprint(model))
        for run in study.plan():
            if run.algorithm == "bruteforce":
                r = fake_result("bruteforce", run.seed, 45.0, n_gen=1, t_per_gen=30.0)
            else:
                base = {"ga": 50.0, "bbbc": 52.0}[run.algorithm] if ec_better else {"ga": 38.0, "bbbc": 39.0}[
                    run.algorithm]
                base += 5.0 if run.experiment.startswith("e2") else 0.0
                r = fake_result(run.algorithm, run.seed, float(base + rng.normal(0, 0.5)), n_gen=6,
                                t_per_gen=float(rng.uniform(0.05, 0.2)))
            store.put_run(study.name, run.experiment, run.group, run.repetition, r, definition=run.definition(),
                          space=run.space.as_dict())
    return study


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    make_store(d / "results.sqlite")
    with ResultStore(d / "results.sqlite") as store:
        written = build_report(store, "tiny", d)
    return d, written


def _tables(md: str):
    """(section heading, header, rows) of every markdown table."""
    out, section, lines = [], "", md.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("## "):
            section = line[3:].strip()
        if line.startswith("| ") and i + 1 < len(lines) and lines[i + 1].startswith("| :---"):
            header = _cells(line)
            rows = []
            i += 2
            while i < len(lines) and lines[i].startswith("| "):
                rows.append(_cells(lines[i]))
                i += 1
            out.append((section, header, rows))
            continue
        i += 1
    return out


def _cells(line: str) -> list[str]:
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]


def _db_values(path, study="tiny"):
    """(experiment, group) → {'optimality': [...], 'time': [...]}, straight from SQL."""
    conn = sqlite3.connect(path)
    out = {}
    for exp, grp, algo, mag, feas, conv, wall in conn.execute(
            "SELECT experiment, group_name, algorithm, magnitude, feasible, convergence_time_s, wall_time_s "
            "FROM runs WHERE study = ?", (study,)):
        d = out.setdefault((exp, grp), {"optimality": [], "time": []})
        if feas and mag is not None:
            d["optimality"].append(mag)
        t = wall if algo == "bruteforce" else conv
        if t is not None:
            d["time"].append(t)
    conn.close()
    return out


def _check_cell(cell: str, values: list[float]):
    """'m ± s' or 'm (single run)' against the values, to the digits shown."""
    m = re.fullmatch(r"(-?\d+\.(\d+)) (?:± (\d+\.\d+)|\(single run\))", cell)
    assert m, f"unexpected cell {cell!r}"
    tol = 0.5 * 10 ** -len(m.group(2)) + 1e-12
    v = np.asarray(values, float)
    assert abs(float(m.group(1)) - v.mean()) <= tol, cell
    if m.group(3) is None:
        assert v.size == 1
    else:
        assert abs(float(m.group(3)) - v.std(ddof=1)) <= tol, cell


def test_report_files_exist(report):
    d, written = report
    for key in ("markdown", "html", "csv", "figure:boxplots", "figure:convergence"):
        assert written[key].exists() and written[key].stat().st_size > 0
    if "figure:closing" in written:
        from PIL import Image

        gif = Image.open(written["figure:closing"])
        assert gif.format == "GIF" and gif.n_frames == 20


def test_the_animation_drawn_in_a_second_process_gives_the_same_files(report, tmp_path):
    """``second_process=True`` (the study with workers) draws the animation in a spawned process
    while this one draws the rest: the same figures byte for byte, and the same report."""
    d, written = report
    with ResultStore(d / "results.sqlite") as store:
        again = build_report(store, "tiny", tmp_path, second_process=True)
    assert again.keys() == written.keys() and "figure:closing" in again
    for key in (k for k in written if k.startswith("figure:")):
        assert again[key].read_bytes() == written[key].read_bytes(), key
    assert again["markdown"].read_text().replace(str(tmp_path), str(d)) == written["markdown"].read_text()


def _measured_columns(header) -> list[tuple[int, str, str]]:
    """(column, measure, formulation) of each measured column: 'optimality (N·mm), published' then
    'measured, paper', 'measured, certified' (the preliminary table: 'optimality (N·mm), measured')."""
    out, measure = [], None
    for j, h in enumerate(header):
        if h.startswith(("optimality", "run time")):
            measure = "optimality" if h.startswith("optimality") else "time"
            if h.endswith(", measured"):
                out.append((j, measure, "paper"))
        elif h.startswith("measured, ") and measure is not None:
            out.append((j, measure, h.split(", ", 1)[1]))
    return out


def test_every_measured_table_cell_traces_to_the_store(report):
    d, _ = report
    md = (d / "report.md").read_text()
    db = _db_values(d / "results.sqlite")
    titles = {"Experiment 1: six": "e1", "Experiment 2: nine": "e2", "Preliminary tests": "pre"}
    checked = 0
    for section, header, rows in _tables(md):
        exp = titles.get(section)
        measured = _measured_columns(header)
        if exp is None or not measured:
            continue
        runs_col = next(j for j, h in enumerate(header) if h.startswith("runs"))
        formulations = sorted({f for _, _, f in measured}, key=["paper", "certified"].index)
        for row in rows:
            counts = row[runs_col].split(" / ")
            for f, count in zip(formulations, counts, strict=True):
                key = exp if f == "paper" else f"{exp}-{f}"
                assert int(count) == len(db[(key, row[0])]["optimality"])
            for j, measure, f in measured:
                _check_cell(row[j], db[(exp if f == "paper" else f"{exp}-{f}", row[0])][measure])
                checked += 1
    # preliminary (paper only): 4 groups × 2; experiment 1: 3 × 2 × 2 formulations; experiment 2: 2 × 2 × 2
    assert checked == 28


def test_statistics_cells_trace_to_the_store(report):
    d, _ = report
    md = (d / "report.md").read_text()
    db = _db_values(d / "results.sqlite")
    stats_rows = {}
    for section, header, rows in _tables(md):
        if header[:2] == ["test", "published"]:
            for r in rows:
                for h, cell in zip(header[2:], r[2:]):
                    stats_rows[(section, h.split(", ", 1)[1], r[0])] = cell
    for measure in ("optimality", "time"):
        for f, exp in (("paper", "e1"), ("certified", "e1-certified")):
            ref = sps.f_oneway(*[db[(exp, g)][measure] for g in ("BF", "GA", "BB-BC")])
            cell = stats_rows[("Experiment 1: six", f, f"one-way ANOVA, {measure}")]
            m = re.match(r"F\((\d+), (\d+)\) = ([\d.]+), (p < 0\.001|p = [\d.]+), η² = ([\d.]+)", cell)
            assert m, cell
            assert (int(m.group(1)), int(m.group(2))) == (2, 6)
            assert abs(float(m.group(3)) - ref.statistic) <= 5e-4 * max(1.0, ref.statistic * 1e-3)
            if ref.pvalue < 0.001:
                assert m.group(4) == "p < 0.001"
            else:
                assert abs(float(m.group(4)[4:]) - ref.pvalue) <= 5e-4
        ga = db[("pre", "GA P10")][measure]
        small = db[("pre", "GA P5")][measure]
        w = sps.ttest_ind(ga, small, equal_var=False)
        cell = stats_rows[("Preliminary tests", "paper", f"GA population GA P10 vs GA P5, {measure}")]
        m = re.match(r"t\(([\d.]+)\) = (-?[\d.]+), (p < 0\.001|p = [\d.]+) \(Welch\)", cell)
        assert m and abs(float(m.group(2)) - w.statistic) <= 5e-4, cell


def test_best_designs_trace_to_the_store(report):
    d, _ = report
    md = (d / "report.md").read_text()
    conn = sqlite3.connect(d / "results.sqlite")

    def best(exp, bf):
        op = "=" if bf else "!="
        mag, design = conn.execute(f"SELECT magnitude, best_design FROM runs WHERE experiment = ? AND algorithm {op} "
                                   "'bruteforce' AND feasible ORDER BY magnitude DESC LIMIT 1", (exp,)).fetchone()
        return mag, json.loads(design)

    table, robustness, by_group = [t for t in _tables(md) if t[0] == "Best designs"]
    _, header, rows = table
    assert header[-2:] == ["magnitude", "certified formulation"]
    expect = {}
    for f, suffix in (("paper", ""), ("certified", "-certified")):
        expect.update({f"Brute force, {f}": best("e1" + suffix, True), f"Evolutionary 9 DVs, {f}": best("e2" + suffix, False),
                       f"Evolutionary 6 DVs, {f}": best("e1" + suffix, False)})
    seen = 0
    for row in rows:
        for label, (mag, design) in expect.items():
            if row[0].startswith(label + " ("):
                seen += 1
                assert abs(float(row[-2]) - mag) <= 5e-4
                for name, cell in zip(header[1:-2], row[1:-2]):
                    assert abs(float(cell) - design[name]) <= 5e-3
    assert seen == 6
    conn.close()


def test_html_is_self_contained(report):
    d, _ = report
    html = (d / "report.html").read_text()
    srcs = re.findall(r'src="([^"]*)"', html)
    assert srcs and all(s.startswith("data:image/") for s in srcs)
    assert "<link" not in html and "<script" not in html
    hrefs = re.findall(r'href="([^"]*)"', html)
    assert all(h.startswith(("http://", "https://", "#", "data:")) for h in hrefs)


def test_report_states_the_caveats_and_the_machine(report):
    d, _ = report
    md = (d / "report.md").read_text()
    assert "reconstruction, not the original device" in md
    assert "Experiment 1 is not reproduced" in md
    assert "BC + CD" in md
    assert "## Machine and software" in md and "CPUs" in md


def _verdicts(md: str) -> dict:
    (table,) = [t for t in _tables(md) if t[0] == "Hypotheses"]
    column = table[1].index("verdict, paper")
    return {row[0]: row[column].strip("*") for row in table[2]}


def test_verdicts_flip_when_the_data_flip(tmp_path):
    verdicts = {}
    for better in (True, False):
        d = tmp_path / f"ec_better_{better}"
        make_store(d / "results.sqlite", ec_better=better)
        with ResultStore(d / "results.sqlite") as store:
            build_report(store, "tiny", d, with_figures=False)
        verdicts[better] = _verdicts((d / "report.md").read_text())
    assert verdicts[True]["H1"] == "supported"
    assert verdicts[False]["H1"] == "not supported"
    # Run times are the same in both stores: H2 does not depend on the magnitudes.
    assert verdicts[True]["H2"] == verdicts[False]["H2"] == "supported"


def test_incomplete_study_is_flagged(tmp_path):
    make_store(tmp_path / "results.sqlite")
    with ResultStore(tmp_path / "results.sqlite") as store:
        store.conn.execute("DELETE FROM runs WHERE experiment = 'e2' AND group_name = 'GA'")
        build_report(store, "tiny", tmp_path, with_figures=False)
    md = (tmp_path / "report.md").read_text()
    assert "Incomplete study" in md
    (table,) = [t for t in _tables(md) if t[0] == "Experiment 2: nine" and t[1][0] == "method"]
    assert table[1][1] == "runs, paper / certified"
    assert [r[:2] for r in table[2]] == [["GA", "0 / 4"], ["BB-BC", "4 / 4"]]
    assert "no data" in table[2][0][table[1].index("measured, paper")]


def test_report_of_a_study_without_runs(tmp_path):
    study = study_from_dict(TINY)
    model = load_model()
    with ResultStore(tmp_path / "results.sqlite") as store:
        store.register_study(study.name, study.seed, study.variant, study.as_dict(), model_to_toml(model),
                             model_fingerprint(model))
        written = build_report(store, "tiny", tmp_path)
    md = written["markdown"].read_text()
    assert "Incomplete study" in md and "No runs stored" in md
    assert set(_verdicts(md).values()) == {"undetermined"}
    assert not any(k.startswith("figure:") for k in written)


def test_robustness_table_rechecks_the_best_designs_on_finer_sweeps(report):
    """The robustness table's verdicts are those of a direct evaluation on each finer sweep."""
    from uhex.model import PUBLISHED, design_vector, load_model
    from uhex import evaluate

    d, _ = report
    md = (d / "report.md").read_text()
    _, header, rows = [t for t in _tables(md) if t[0] == "Best designs"][1]
    assert header[1:4] == ["10° sweep", "5° sweep", "1° sweep"]
    model = load_model()
    row = next(r for r in rows if r[0] == "Evolutionary, published")
    for col, step in ((1, 10.0), (2, 5.0), (3, 1.0)):
        ev = evaluate(design_vector(PUBLISHED["evolutionary"][0]), model.replace(sweep_step_deg=step))
        assert (row[col] == "feasible") == bool(ev.feasible[0])


def test_robustness_by_group_counts_trace_to_the_store(report):
    """One row per EC group; its run count and its 1° count match the store and a direct evaluation."""
    from uhex.model import design_vector, load_model
    from uhex import evaluate

    d, _ = report
    md = (d / "report.md").read_text()
    _, header, rows = [t for t in _tables(md) if t[0] == "Best designs"][2]
    conn = sqlite3.connect(d / "results.sqlite")
    model = load_model().replace(sweep_step_deg=1.0)
    for row in rows:
        designs = [json.loads(r[0]) for r in conn.execute(
            "SELECT best_design FROM runs WHERE experiment = ? AND group_name = ? AND feasible", (row[0], row[1]))]
        assert int(row[2]) == len(designs)
        holds = evaluate(__import__("numpy").array([design_vector(x) for x in designs]), model).feasible
        assert int(row[header.index("hold on 1°")]) == int(holds.sum())
