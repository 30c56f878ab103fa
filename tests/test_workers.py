"""Worker processes end when their parent dies (issue 14, item 3).

The parent — ``uhex bruteforce … --workers 2`` or ``uhex reproduce --quick --workers 2`` —
is killed with ``kill -9``, which runs no clean-up at all; every process it had started
(the workers and multiprocessing's resource tracker) must be gone a few seconds later.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from uhex.workers import die_with_parent, process_pool

psutil = pytest.importorskip("psutil")   # installed with dask[distributed]


def _alive(p) -> bool:
    """Running and not a zombie (an orphan's zombie may wait for a PID 1 that never reaps it)."""
    try:
        return p.is_running() and p.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _cmdline(p) -> str:
    """A process's command line; '' for one that ended meanwhile (a short-lived helper process)."""
    try:
        return " ".join(p.cmdline())
    except (psutil.NoSuchProcess, psutil.ZombieProcess, psutil.AccessDenied):
        return ""


def _workers(parent) -> list:
    return [c for c in parent.children(recursive=True) if "spawn_main" in _cmdline(c)]


def _kill_parent_and_check(argv, n_workers=2, timeout=120.0):
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    parent = psutil.Process(proc.pid)
    children = []
    try:
        t0 = time.monotonic()
        while len(_workers(parent)) < n_workers:
            assert proc.poll() is None, f"the command ended before its workers started: {proc.stderr.read()!r}"
            assert time.monotonic() - t0 < timeout, "the workers never started"
            time.sleep(0.05)
        children = parent.children(recursive=True)     # the workers and the resource tracker
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 10.0
        while any(_alive(c) for c in children) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = [(c.pid, _cmdline(c)[:80]) for c in children if _alive(c)]
        assert not left, f"processes left running after kill -9 of their parent: {left}"
    finally:
        if proc.poll() is None:
            proc.kill()
        for c in children:
            if _alive(c):
                c.kill()
        proc.stderr.close()
    return children


def test_bruteforce_workers_die_with_a_killed_parent(tmp_path):
    argv = [sys.executable, "-m", "uhex.cli.bruteforce", "--step", "4", "--backend", "numpy", "--workers", "2",
            "--no-progress", "--checkpoint", str(tmp_path / "bf.json")]
    children = _kill_parent_and_check(argv)
    assert len(children) >= 2


def test_reproduce_workers_die_with_a_killed_parent(tmp_path):
    argv = [sys.executable, "-m", "uhex.cli.main", "reproduce", "--quick", "--workers", "2", "--out",
            str(tmp_path / "out")]
    children = _kill_parent_and_check(argv)
    assert len(children) >= 2


def _ppid_and_mechanism(parent_pid):
    return os.getppid(), die_with_parent(parent_pid)


def test_the_pool_arms_a_parent_death_mechanism():
    with process_pool(1) as pool:
        ppid, how = pool.submit(_ppid_and_mechanism, os.getpid()).result(timeout=120)
    assert ppid == os.getpid()
    assert how == ("prctl" if sys.platform.startswith("linux") else "watchdog")


def _kernel_threads() -> int:
    from uhex.backend import get_threads

    return get_threads()


def test_the_studys_workers_share_the_cores():
    """Each of the study's workers runs its kernels on cores // workers threads (numba's default
    is every core, which oversubscribes the machine as soon as two workers compute at once)."""
    from uhex.study.reproduce import study_pool
    from uhex.workers import cores_each

    cores = cores_each(1)
    for workers in (1, 2):
        with study_pool(workers) as pool:
            assert pool.submit(_kernel_threads).result(timeout=300) == max(1, cores // workers)


def _take_lock_then_mark(name: str, mark: str) -> None:
    from pathlib import Path

    from uhex.workers import compile_lock

    Path(mark + ".asking").write_text("asking")
    with compile_lock(name):
        Path(mark).write_text("taken")


def test_a_second_process_waits_for_the_compile_lock(tmp_path):
    """While one process holds :func:`uhex.workers.compile_lock` (compiling the kernels), another
    that asks for it waits; it goes on once the first lets go (then it loads numba's cache)."""
    import multiprocessing as mp

    from uhex.workers import compile_lock

    name, mark = f"test-{os.getpid()}", tmp_path / "taken"
    with compile_lock(name):
        child = mp.get_context("spawn").Process(target=_take_lock_then_mark, args=(name, str(mark)))
        child.start()
        asking = tmp_path / "taken.asking"
        for _ in range(1200):                # until the child asks for the lock (it imports uhex first)
            if asking.exists() or not child.is_alive():
                break
            time.sleep(0.1)
        time.sleep(2.0)                      # ample time to take a free lock
        assert asking.exists() and not mark.exists(), "the second process took a lock that was held"
    child.join(timeout=120)
    assert child.exitcode == 0 and mark.read_text() == "taken"


def test_the_study_pool_compiles_the_certified_kernels_first(monkeypatch, tmp_path):
    """With certified runs to do, the pool's first task compiles the certified kernels (one worker,
    while the others run the paper's runs, queued first); with paper runs only, nothing is compiled ahead."""
    from types import SimpleNamespace

    from uhex.study import reproduce

    submitted, queued = [], []
    pool = SimpleNamespace(submit=lambda fn, *args: submitted.append(fn))
    monkeypatch.setattr(reproduce, "study_pool", lambda workers: pool)
    monkeypatch.setattr(reproduce, "run_on", lambda executor, jobs, *rest: submitted.append(len(jobs))
                        or queued.extend(jobs))
    monkeypatch.setattr(reproduce, "_run_job", lambda session, run, checkpoint=False: run)
    monkeypatch.setattr(reproduce, "_run_serial", lambda session, runs: submitted.append(("after", runs)))
    session = SimpleNamespace(workers=2, model=None, progress=reproduce.StudyProgress(), out_dir=tmp_path)
    paper = SimpleNamespace(algorithm="ga", formulation="paper", experiment="experiment1")
    certified = SimpleNamespace(algorithm="bbbc", formulation="certified", experiment="experiment1-certified")
    reproduce._run_pool(session, [paper, paper], [])
    assert submitted == [2]
    submitted.clear()
    reproduce._run_pool(session, [paper, certified], [])
    assert submitted == [reproduce._warm_up_certified, 2]
    # the paper's runs queue before every certified one, each kind in the study's order
    paper2 = SimpleNamespace(algorithm="bbbc", formulation="paper", experiment="experiment2")
    certified2 = SimpleNamespace(algorithm="ga", formulation="certified", experiment="experiment2-certified")
    queued.clear()
    reproduce._run_pool(session, [paper, certified, paper2, certified2], [])
    assert queued == [paper, paper2, certified, certified2]
    # brute force over a grid of up to POOL_GRID_MAX designs is a task like the others; a larger
    # one runs afterwards on every worker
    from uhex.problem.spaces import get_space

    def grid(formulation, step):
        return SimpleNamespace(algorithm="bruteforce", formulation=formulation, experiment="experiment1",
                               space=get_space("experiment1"), settings={"step": step})
    small, small_certified, large = grid("paper", 4.0), grid("certified", 4.0), grid("paper", 1.0)
    queued.clear(), submitted.clear()
    reproduce._run_pool(session, [small_certified, paper, large, small, certified], [])
    assert queued == [paper, small, small_certified, certified]
    assert submitted == [reproduce._warm_up_certified, 4, ("after", [large])]
