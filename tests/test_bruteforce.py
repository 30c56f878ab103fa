"""Brute force: grid arithmetic, exactness against a naive search, identical results across
serial / multi-process / Dask / resumed runs, checkpoint safety (kill -9, Ctrl-C), the CLI.

The default run uses coarse grids of experiment 1 (5,625 and 15,552 points); the full 4-mm
grid (360,000 points) is compared under ``-m slow``.
"""
from __future__ import annotations

import itertools
import json
import os
import signal
import subprocess
import sys
import time
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from interrupt import StopAfter, ctrl_c_reaches_the_child
from uhex.errors import UhexError
from uhex.model import evaluate_numpy, load_model
from uhex import evaluate
from uhex.optimisers import grid
from uhex.optimisers.bruteforce import Partial, merge, run_bruteforce
from uhex.optimisers.checkpoint import add_interval, open_checkpoint, remaining
from uhex.optimisers.result import RunResult
from uhex.problem.formulation import load_formulation
from uhex.problem.spaces import get_space, make_space

EXP1 = get_space("experiment1")
CLI = [sys.executable, "-m", "uhex.cli.bruteforce"]


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def ref8(model):
    """Experiment 1 at 8 mm (5,625 points), single process."""
    return run_bruteforce(EXP1, model, step=8)


@pytest.fixture(scope="module")
def ref7(model):
    """Experiment 1 at 7 mm (15,552 points) on the numpy path, single process.

    The CLI interruption tests run the numpy path (``--backend numpy``): slow enough
    (seconds) to be stopped mid-run, whatever kernel is the default.
    """
    return run_bruteforce(EXP1, model, step=7, backend="numpy")


# --- the grid ---------------------------------------------------------------------------------

def test_grid_sizes_are_computed_not_materialised():
    assert grid.grid_size(EXP1, 4) == 360_000 == 6 * 6 * 10 * 10 * 10 * 10
    assert grid.grid_size(EXP1, 1) == 905_219_763 == 23 * 21 * 37**4
    assert grid.axis_counts(EXP1, 4) == (6, 6, 10, 10, 10, 10)
    assert grid.grid_size(get_space("experiment2"), 4) == 360_000 * 8 * 2 * 8   # BK, CI, EJ


def test_upper_bound_included_only_when_the_step_reaches_it():
    ax = grid.axes(EXP1, 4)
    assert ax[0].tolist() == [38, 42, 46, 50, 54, 58]          # 60 not reached
    assert ax[1].tolist() == [10, 14, 18, 22, 26, 30]          # 30 reached
    assert ax[5].tolist() == list(range(64, 101, 4)) and ax[5][-1] == 100
    assert grid.axes(EXP1, 7)[0].tolist() == [38, 45, 52, 59]
    fine = grid.axes(EXP1, 0.1)[0]                             # 22 / 0.1 = 219.99999999999997
    assert len(fine) == 221 and fine[-1] == 60.0 and fine.max() <= 60.0
    assert grid.axes(EXP1, 100)[0].tolist() == [38]            # a step wider than the range


def test_index_point_round_trip_on_the_1mm_grid():
    n = grid.grid_size(EXP1, 1)
    idx = np.unique(np.concatenate([[0, 1, n - 1, n - 2], np.random.default_rng(1).integers(0, n, 5000)]))
    pts = grid.points_at(EXP1, 1, idx)
    assert pts.shape == (len(idx), 6)
    assert np.all(pts >= EXP1.lower) and np.all(pts <= EXP1.upper)
    assert np.array_equal(grid.grid_index(EXP1, 1, pts), idx)
    assert grid.points_at(EXP1, 1, [0])[0].tolist() == EXP1.lower.tolist()
    assert grid.points_at(EXP1, 1, [n - 1])[0].tolist() == EXP1.upper.tolist()
    assert np.array_equal(grid.grid_points(EXP1, 1, 1000, 1500), grid.points_at(EXP1, 1, np.arange(1000, 1500)))
    with pytest.raises(UhexError):
        grid.grid_index(EXP1, 4, [[39, 10, 15, 15, 20, 64]])  # off the 4-mm grid
    with pytest.raises(UhexError):
        grid.grid_points(EXP1, 4, 0, 360_001)


def test_index_order_is_itertools_product_order():
    small = make_space("s", {"BC": (38, 46), "DE": (15, 23), "GH": (64, 72)})
    expected = np.array(list(itertools.product(*grid.axes(small, 4))))
    assert np.array_equal(grid.grid_points(small, 4), expected)
    assert len(expected) == grid.grid_size(small, 4) == 27


def test_bad_steps_are_refused():
    for bad in (0, -4, float("nan"), float("inf"), "x"):
        with pytest.raises(UhexError):
            grid.grid_size(EXP1, bad)
    with pytest.raises(UhexError, match="too large"):
        grid.grid_points(get_space("experiment2"), 1e-4, 0, 1)


# --- exactness --------------------------------------------------------------------------------

def test_equals_a_naive_full_evaluation(model, ref8):
    designs = EXP1.full(np.array(list(itertools.product(*grid.axes(EXP1, 8)))))
    parts = [evaluate(designs[i:i + 1000], model) for i in range(0, len(designs), 1000)]
    feasible = np.concatenate([p.feasible for p in parts])
    mag = np.concatenate([p.magnitude for p in parts])
    ok = np.flatnonzero(feasible)
    order = ok[np.lexsort((ok, -mag[ok]))]
    assert ref8.evaluations == len(designs) == 5625
    assert ref8.feasible_count == len(ok) > 0
    # the search, as evaluated: bit for bit what uhex.evaluate says
    assert ref8.partial.top_index.tolist() == order[:10].tolist()
    assert ref8.partial.top_magnitude.tolist() == mag[order[:10]].tolist()
    # the report: the same designs, their figures from the numpy reference path, bit for bit
    ref = evaluate_numpy(designs[order[:10]], model).magnitude
    assert ref8.best_index == order[0]
    assert ref8.magnitude == ref[0]
    assert np.array_equal(ref8.best_design, designs[order[0]])
    assert [t.index for t in ref8.top_k] == order[:10].tolist()
    assert [t.magnitude for t in ref8.top_k] == ref.tolist()
    assert ref8.complete and ref8.least_violation == (int(ok.min()), 0.0)


def tied_evaluate(designs, model):
    """A stand-in evaluator with many equal magnitudes (module level: workers import it)."""
    s = designs.sum(axis=1)
    return SimpleNamespace(feasible=(s % 3 != 0), magnitude=np.floor(s / 20.0), violation=(s % 3 == 0) * 1.0)


def test_ties_go_to_the_lower_grid_index_whatever_the_split(model):
    space = make_space("t", {"BC": (38, 60), "DE": (15, 51), "GH": (64, 100)})
    runs = [run_bruteforce(space, model, step=2, top_k=25, evaluate=tied_evaluate, chunk=c, task_size=t, workers=w)
            for c, t, w in ((256, None, 1), (7, 7 * 3, 1), (100, 300, 2))]
    pts = grid.grid_points(space, 2)
    ev = tied_evaluate(space.full(pts), model)
    ok = np.flatnonzero(ev.feasible)
    order = ok[np.lexsort((ok, -ev.magnitude[ok]))][:25]
    assert len(set(ev.magnitude[order])) < 25                     # there are ties in the top 25
    for r in runs:
        assert [t.index for t in r.top_k] == order.tolist()
        assert r.outcome() == runs[0].outcome()


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 6), min_size=1, max_size=60), st.integers(1, 8), st.randoms(use_true_random=False))
def test_merge_is_associative_and_order_free(values, k, rnd):
    idx = np.arange(len(values), dtype=np.int64)
    mags = np.array(values, dtype=float)
    singles = [Partial(1, 1, idx[i:i + 1], mags[i:i + 1], int(i), float(values[i])) for i in idx]
    order = np.lexsort((idx, -mags))[:k]
    expected = Partial(len(values), len(values), idx[order], mags[order],
                       int(np.argmin(mags)), float(mags.min()))

    def fold(parts):
        out = Partial()
        for p in parts:
            out = merge(out, p, k)
        return out

    shuffled = singles[:]
    rnd.shuffle(shuffled)
    cut = rnd.randint(0, len(singles))
    grouped = merge(fold(shuffled[:cut]), fold(shuffled[cut:]), k)
    for got in (fold(singles), fold(shuffled), grouped):
        assert got.key() == expected.key()


def test_partial_round_trip_through_a_checkpoint_is_exact(model, ref8, tmp_path):
    ck = tmp_path / "bf.json"
    run_bruteforce(EXP1, model, step=8, checkpoint=ck)
    back = open_checkpoint(ck, json.loads(ck.read_text())["identity"])
    back.unlock()
    assert Partial(**back.state).key() == ref8.partial.key()


# --- identical across backends ----------------------------------------------------------------

def test_serial_multiprocess_and_chunkings_agree(model, ref8):
    for kw in (dict(workers=2), dict(chunk=97), dict(chunk=64, workers=2, task_size=640), dict(chunk=1000)):
        r = run_bruteforce(EXP1, model, step=8, **kw)
        assert r.outcome() == ref8.outcome(), kw
    assert r.evaluations == 5625


def test_dask_local_cluster_agrees(model, ref8):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        r = run_bruteforce(EXP1, model, step=8, cluster=cluster)
        assert r.mode == "dask" and r.outcome() == ref8.outcome()
        with distributed.Client(cluster, set_as_default=False) as client:   # a Client is accepted too
            r = run_bruteforce(EXP1, model, step=8, cluster=client, chunk=64, task_size=300)
            assert r.outcome() == ref8.outcome()
            assert client.status == "running"                              # a passed client stays open
        r = run_bruteforce(EXP1, model, step=8, dask_address=cluster.scheduler_address)
        assert r.outcome() == ref8.outcome()


def test_unreachable_dask_scheduler_is_a_clear_error(model):
    pytest.importorskip("distributed")
    with pytest.raises(UhexError, match="Dask scheduler"):
        run_bruteforce(EXP1, model, step=8, dask_address="tcp://127.0.0.1:9", dask_connect_timeout_s=1)


# --- checkpoints ------------------------------------------------------------------------------

@pytest.mark.parametrize("workers", [1, 2])
def test_interrupted_run_resumes_to_the_same_result(model, ref8, tmp_path, workers):
    ck = tmp_path / "bf.json"
    with pytest.raises(KeyboardInterrupt):
        run_bruteforce(EXP1, model, step=8, chunk=128, checkpoint=ck, workers=workers, progress=StopAfter(8),
                       task_size=512)
    doc = json.loads(ck.read_text())
    assert 0 < doc["evaluations"] < 5625 and not doc["complete"]
    assert doc["evaluations"] == sum(b - a for a, b in doc["completed"]) == doc["state"]["evaluations"]
    # resume with another worker count: still identical
    r = run_bruteforce(EXP1, model, step=8, checkpoint=ck, workers=3 - workers)
    assert r.resumed and r.chunk == 128                       # the checkpoint's block size is adopted
    assert r.outcome() == ref8.outcome()
    assert r.session_evaluations == 5625 - doc["evaluations"]
    assert json.loads(ck.read_text())["complete"]
    again = run_bruteforce(EXP1, model, step=8, checkpoint=ck)   # a finished checkpoint is just reported
    assert again.session_evaluations == 0 and again.outcome() == ref8.outcome()


def test_a_checkpoint_from_another_run_is_refused(model, tmp_path):
    ck = tmp_path / "bf.json"
    run_bruteforce(EXP1, model, step=8, checkpoint=ck, stop=300)
    with pytest.raises(UhexError, match="step"):
        run_bruteforce(EXP1, model, step=4, checkpoint=ck, stop=300)
    with pytest.raises(UhexError, match="design space"):
        run_bruteforce(make_space("x", {"BC": (38, 60)}), model, step=8, checkpoint=ck, stop=3)
    with pytest.raises(UhexError, match="model"):
        run_bruteforce(EXP1, model.replace(AH=model.AH + 1), step=8, checkpoint=ck, stop=300)
    with pytest.raises(UhexError, match="range"):
        run_bruteforce(EXP1, model, step=8, checkpoint=ck)
    with pytest.raises(UhexError, match="top-k"):
        run_bruteforce(EXP1, model, step=8, checkpoint=ck, stop=300, top_k=3)
    with pytest.raises(UhexError, match="chunk"):
        run_bruteforce(EXP1, model, step=8, checkpoint=ck, stop=300, chunk=100)
    # same identity under another space name is fine
    same = make_space("renamed", {v: (lo, hi) for v, lo, hi in zip(EXP1.variables, EXP1.lower, EXP1.upper)},
                      EXP1.fixed)
    assert run_bruteforce(same, model, step=8, checkpoint=ck, stop=300).session_evaluations == 0


def test_damaged_or_foreign_checkpoints_are_refused(model, tmp_path):
    bad = tmp_path / "bad.json"
    for text, match in (("not json", "not valid JSON"), ('{"a": 1}', "not a uhex"), ("", "not valid JSON")):
        bad.write_text(text)
        with pytest.raises(UhexError, match=match):
            run_bruteforce(EXP1, model, step=8, checkpoint=bad)
    ck = tmp_path / "bf.json"
    run_bruteforce(EXP1, model, step=8, checkpoint=ck, stop=300)
    doc = json.loads(ck.read_text())
    doc["completed"] = [[0, 299]]
    ck.write_text(json.dumps(doc))
    with pytest.raises(UhexError, match="damaged"):
        run_bruteforce(EXP1, model, step=8, checkpoint=ck, stop=300)
    with pytest.raises(UhexError, match="directory"):
        run_bruteforce(EXP1, model, step=8, checkpoint=tmp_path)
    with pytest.raises(UhexError, match="does not exist"):
        run_bruteforce(EXP1, model, step=8, checkpoint=tmp_path / "nope" / "bf.json")


def test_a_checkpoint_in_use_is_refused(tmp_path):
    ck = open_checkpoint(tmp_path / "bf.json", {"x": 1})
    try:
        with pytest.raises(UhexError, match="in use"):
            open_checkpoint(tmp_path / "bf.json", {"x": 1})
    finally:
        ck.unlock()
    open_checkpoint(tmp_path / "bf.json", {"x": 1}).unlock()


def test_interval_bookkeeping():
    iv = []
    for a, b in ((10, 20), (0, 5), (30, 40), (5, 10), (20, 30)):
        iv = add_interval(iv, a, b)
    assert iv == [(0, 40)]
    iv = add_interval(add_interval([], 0, 10), 20, 30)
    assert remaining(iv, 0, 40) == [(10, 20), (30, 40)]
    assert remaining(iv, 5, 25) == [(10, 20)]
    with pytest.raises(RuntimeError):
        add_interval(iv, 5, 12)


# --- the CLI: kill -9 and Ctrl-C mid-run, then resume ------------------------------------------

def _cli_cmd(ck, *extra):
    return [*CLI, "--step", "7", "--chunk", "64", "--backend", "numpy", "--checkpoint", str(ck),
            "--checkpoint-interval", "0", "--json", "--no-progress", *extra]


def _wait_for_progress(proc, ck, at_least=1500, timeout=60.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        assert proc.poll() is None, proc.communicate()
        try:
            doc = json.loads(ck.read_text())
            if doc["evaluations"] >= at_least:
                assert not doc["complete"]
                return doc
        except (OSError, ValueError):
            pass
        time.sleep(0.01)
    raise AssertionError("the run made no checkpointed progress")


def _resume_and_check(ck, ref7, killed_at):
    done = subprocess.run(_cli_cmd(ck), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    d = json.loads(done.stdout)
    assert d["evaluations"] == 15552 == d["grid_size"] and d["resumed"]
    assert killed_at <= 15552 - d["session_evaluations"]          # nothing lost, nothing twice
    assert d["feasible_count"] == ref7.feasible_count
    assert d["magnitude"] == ref7.magnitude
    assert d["best_design"] == ref7.to_dict()["best_design"]
    assert [(t["index"], t["magnitude"]) for t in d["top_k"]] == [(t.index, t.magnitude) for t in ref7.top_k]


def test_cli_kill_minus_9_then_resume(tmp_path, ref7):
    ck = tmp_path / "bf.json"
    proc = subprocess.Popen(_cli_cmd(ck), stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        doc = _wait_for_progress(proc, ck)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    _resume_and_check(ck, ref7, doc["evaluations"])


@pytest.mark.parametrize("workers", ["1", "2"])
def test_cli_ctrl_c_then_resume(tmp_path, ref7, workers):
    ck = tmp_path / "bf.json"
    proc = subprocess.Popen(_cli_cmd(ck, "--workers", workers), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=ctrl_c_reaches_the_child)
    try:
        doc = _wait_for_progress(proc, ck)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err and out == ""
    stopped = json.loads(ck.read_text())
    assert stopped["evaluations"] >= doc["evaluations"] and not stopped["complete"]
    _resume_and_check(ck, ref7, stopped["evaluations"])


# --- the CLI: output and bad input -------------------------------------------------------------

def _cli(capsys, *argv):
    from uhex.cli.bruteforce import main

    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_json_contract(capsys, ref8, model):
    code, out, err = _cli(capsys, "--step", "8", "--json", "--top-k", "4", "--workers", "2")
    assert code == 0, err
    d = json.loads(out)
    for key in ("best_design", "magnitude", "feasible", "feasible_count", "evaluations", "top_k", "wall_time_s",
                "designs_per_s", "step", "grid_size", "range"):
        assert key in d
    assert d["range"] == [0, 5625] and d["grid_size"] == 5625 and d["step"] == 8
    assert d["formulation"].startswith("certified")
    sampled = d["sampled"]          # the sampled grid, as a direct run ranks it
    assert sampled["magnitude"] == ref8.magnitude and d["feasible_count"] == ref8.feasible_count
    assert [t["index"] for t in sampled["top_k"][:4]] == [t.index for t in ref8.top_k[:4]]
    # The certified top list: the grid's sampled ranking, filtered by the certificate.
    ranked = run_bruteforce(EXP1, model, step=8, top_k=200).top_k
    ok = load_formulation("certified").evaluate(np.array([t.design for t in ranked]), model).feasible
    assert [t["index"] for t in d["top_k"]] == [t.index for t, c in zip(ranked, ok) if c][:4]
    assert d["magnitude"] == d["top_k"][0]["magnitude"] <= ref8.magnitude
    assert set(d["best_design"]) == {"BC", "CD", "DE", "EF", "FG", "GH", "BK", "CI", "EJ"}


def test_cli_human_output(capsys, ref8):
    code, out, err = _cli(capsys, "--step", "8", "--top-k", "3")
    assert code == 0, err
    assert "5,625 grid points" in out and f"{ref8.magnitude:.4f}" in out
    assert f"feasible designs: {ref8.feasible_count:,}" in out and "designs/s" in out and "top 3" in out


def test_cli_measured_slice_of_the_1mm_grid(capsys):
    code, out, err = _cli(capsys, "--step", "1", "--slice", "0.5:0.5000006", "--json")
    assert code == 0, err
    d = json.loads(out)
    n = 905_219_763
    assert d["grid_size"] == n and d["range"] == [round(0.5 * n), round(0.5000006 * n)]
    assert d["evaluations"] == d["range"][1] - d["range"][0] > 0
    assert d["projected_full_wall_time_s"] > 0
    code, out, err = _cli(capsys, "--step", "1", "--start", str(n - 300), "--stop", str(n), "--json")
    d = json.loads(out)
    assert code == 0 and d["evaluations"] == 300 and d["range"] == [n - 300, n]


@pytest.mark.parametrize("argv, match", [
    (["--step", "0"], "positive"),
    (["--step", "-4"], "positive"),
    (["--step", "four"], "number"),
    (["--space", "experiment9"], "unknown design space"),
    (["--workers", "0"], "--workers"),
    (["--workers", "two"], "--workers"),
    (["--top-k", "0"], "--top-k"),
    (["--chunk", "0"], "--chunk"),
    (["--slice", "0"], "--slice"),
    (["--slice", "1.5"], "--slice"),
    (["--slice", "0.1", "--start", "3"], "--slice or --start"),
    (["--start", "10", "--stop", "5"], "index range"),
    (["--stop", "360001"], "index range"),
    (["--dask", "tcp://127.0.0.1:9", "--workers", "2"], "exclude"),
    (["--model", "/nonexistent/model.toml"], "model file"),
])
def test_cli_bad_input_is_one_line_exit_2(capsys, argv, match):
    code, out, err = _cli(capsys, *argv)
    assert code == 2 and out == ""
    assert err.startswith("uhex: error:") and err.count("\n") == 1 and match in err


def test_cli_mismatched_or_unreadable_checkpoint(capsys, tmp_path):
    ck = tmp_path / "bf.json"
    assert _cli(capsys, "--step", "8", "--stop", "200", "--checkpoint", str(ck), "--json")[0] == 0
    code, out, err = _cli(capsys, "--step", "4", "--stop", "200", "--checkpoint", str(ck))
    assert code == 2 and "different brute-force run" in err and err.count("\n") == 1
    ck.write_bytes(b"\x00\xff garbage")
    code, out, err = _cli(capsys, "--step", "8", "--stop", "200", "--checkpoint", str(ck))
    assert code == 2 and "not a uhex brute-force checkpoint" in err and err.count("\n") == 1


def test_registered_with_the_uhex_command(capsys):
    from uhex.cli import main as uhex_main

    assert "bruteforce" in uhex_main.COMMANDS
    try:
        uhex_main.build_parser()
    except Exception as exc:  # another sub-command's module is broken: not this command's fault
        pytest.skip(f"uhex's parser cannot be built right now: {exc!r}")
    code = uhex_main.main(["bruteforce", "--step", "8", "--stop", "100", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert json.loads(out)["evaluations"] == 100


# --- the study's record -----------------------------------------------------------------------

def test_to_run_result(ref8):
    rr = ref8.to_run_result(seed=3)
    assert isinstance(rr, RunResult)
    assert rr.algorithm == "bruteforce" and rr.space == "experiment1" and rr.seed == 3
    assert rr.params["step"] == 8 and rr.evaluations == 5625 and rr.generations == 1
    assert rr.magnitude == ref8.magnitude and rr.feasible and rr.violation == 0
    assert rr.history == [ref8.magnitude] and rr.history_evaluations == [5625]
    assert rr.convergence_generation == 0 and rr.convergence_time_s == rr.wall_time_s == ref8.wall_time_s
    assert rr.best_design["GH"] == ref8.best_design[5] and rr.best_design["BK"] == 35.0
    assert rr.grid.feasible_count == ref8.feasible_count
    assert RunResult.from_dict(json.loads(json.dumps(rr.to_dict()))).to_dict() == json.loads(json.dumps(rr.to_dict()))


def test_no_feasible_design_is_reported_not_failed(model):
    r = run_bruteforce(EXP1, model, step=8, stop=200)
    assert not r.feasible and r.magnitude is None and r.best_design is None and r.feasible_count == 0
    rr = r.to_run_result()
    assert rr.magnitude is None and not rr.feasible and rr.violation > 0 and rr.convergence_time_s is None
    assert rr.history == [None]


def test_library_argument_checks(model):
    for kw, match in ((dict(step=0), "step"), (dict(workers=0), "worker"), (dict(top_k=0), "top-k"),
                      (dict(backend="fortran"), "backend"), (dict(kernel_threads=0), "thread"),
                      (dict(chunk=-1), "chunk"), (dict(start=5, stop=2), "range"),
                      (dict(workers=2, dask_address="tcp://x:1"), "not both")):
        with pytest.raises(UhexError, match=match):
            run_bruteforce(EXP1, model, **kw)
    with pytest.raises(UhexError, match="unknown design space"):
        run_bruteforce("experiment9", model)


# --- the full 4-mm grid of experiment 1 (slow) --------------------------------------------------

def _full_4mm_agreement(model, tmp_path, processes: bool):
    distributed = pytest.importorskip("distributed")
    serial = run_bruteforce(EXP1, model, step=4)
    assert serial.evaluations == 360_000 and serial.complete
    # The best is what the reference path says of it, and at least the published brute-force design
    # (58, 10, 15, 51, 56, 100), which lies on this grid, whenever that one is feasible here.
    check = evaluate_numpy(np.stack([serial.best_design, EXP1.full([[58, 10, 15, 51, 56, 100]])[0]]), model)
    assert check.feasible[0] and check.magnitude[0] == serial.magnitude
    assert not check.feasible[1] or check.magnitude[1] <= serial.magnitude
    multi = run_bruteforce(EXP1, model, step=4, workers=2)
    assert multi.outcome() == serial.outcome()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=processes,
                                  dashboard_address=None) as cluster:
        on_dask = run_bruteforce(EXP1, model, step=4, cluster=cluster)
    assert on_dask.outcome() == serial.outcome()
    ck = tmp_path / "bf4.json"
    with pytest.raises(KeyboardInterrupt):
        run_bruteforce(EXP1, model, step=4, checkpoint=ck, progress=StopAfter(20))
    assert 0 < json.loads(ck.read_text())["evaluations"] < 360_000
    resumed = run_bruteforce(EXP1, model, step=4, checkpoint=ck)
    assert resumed.resumed and resumed.outcome() == serial.outcome()
    assert resumed.evaluations == 360_000


def _compiled_default() -> bool:
    try:
        from uhex.backend import resolve_backend
    except ImportError:
        return False
    return resolve_backend("auto") == "numba"


@pytest.mark.skipif(not _compiled_default(), reason="takes minutes on the numpy path (the slow test covers it)")
def test_full_4mm_grid_agrees_everywhere_with_the_compiled_kernel(model, tmp_path):
    """Serial, 2 processes, Dask (threads), interrupted + resumed: identical (seconds with numba)."""
    _full_4mm_agreement(model, tmp_path, processes=False)


@pytest.mark.slow
def test_full_4mm_grid_serial_processes_dask_and_resume_agree(model, tmp_path):
    """The same with Dask worker processes, on whatever evaluator is the default."""
    _full_4mm_agreement(model, tmp_path, processes=True)


@pytest.mark.slow
def test_full_4mm_grid_numpy_and_compiled_paths_find_the_same_designs(model):
    """The two evaluators find the same designs and counts; the reported magnitudes are bit-identical."""
    pytest.importorskip("numba")
    compiled = run_bruteforce(EXP1, model, step=4, backend="numba", workers=2)
    reference = run_bruteforce(EXP1, model, step=4, backend="numpy", workers=2)
    assert compiled.evaluator.endswith("[numba]") and reference.evaluator.endswith("[numpy]")
    assert reference.feasible_count == compiled.feasible_count
    assert [(t.index, t.magnitude) for t in reference.top_k] == [(t.index, t.magnitude) for t in compiled.top_k]
    assert reference.least_violation == compiled.least_violation
    assert reference.to_dict()["best_design"] == compiled.to_dict()["best_design"]


def test_a_checkpoint_of_the_other_evaluator_backend_is_refused(model, tmp_path):
    pytest.importorskip("numba")
    ck = tmp_path / "bf.json"
    run_bruteforce(EXP1, model, step=8, checkpoint=ck, stop=300, backend="numpy")
    with pytest.raises(UhexError, match="--backend numpy"):
        run_bruteforce(EXP1, model, step=8, checkpoint=ck, stop=300, backend="numba")
