"""The progress of ``uhex reproduce --workers N`` / ``--dask ADDRESS`` shows what the workers do.

The states the study reports (workers, threads, runs running / queued / done, a worker lost
and its runs run again) are checked as recorded, on a local process pool and on a Dask
``LocalCluster`` with a worker killed mid-way; and the CLI's bars show them readably.
"""
from __future__ import annotations

import io
import os
import re
import signal
import threading
import time
import tomllib

import pytest
from rich.console import Console

from test_reproduce import SMALL_STUDY, _rows
from uhex.cli.progress import ProgressDisplay
from uhex.cli.reproduce import StudyBars
from uhex.study import reproduce as study_reproduce
from uhex.study.cluster import ClusterState, PoolWatch
from uhex.study.definitions import study_from_dict
from uhex.study.reproduce import StudyProgress, reproduce

ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")
#: SMALL_STUDY with the paper's population and generations: runs long enough to be caught running.
PAPER_SIZED = SMALL_STUDY.replace("pop_size = 16", "pop_size = 300").replace("n_gen = 8", "n_gen = 50")


class Recorder(StudyProgress):
    def __init__(self):
        self.states: list[ClusterState] = []

    def cluster(self, state):
        self.states.append(state)


def test_a_state_describes_workers_and_runs():
    s = ClusterState(workers=2, threads=4, running=2, queued=5, done=3)
    assert s.describe() == "2 workers, 4 threads · 2 running, 5 queued, 3 done"
    lost = ClusterState(1, 1, 1, 0, 8, lost_workers=1, retried=1)
    assert lost.tasks() == "1 running, 0 queued, 8 done, 1 worker lost, 1 run run again"


def test_a_pool_is_read_from_its_futures():
    from concurrent.futures import Future

    futures = [Future() for _ in range(5)]
    for f in futures[:2]:
        f.set_running_or_notify_cancel()
    assert PoolWatch(3).state(set(futures), done=4) == ClusterState(3, 3, 2, 3, 4)


def _check_counts(states, runs: int) -> None:
    for s in states:
        assert s.running + s.queued + s.done == runs and s.running <= s.threads
    assert states[0].done == 0 and states[-1] == ClusterState(states[-1].workers, states[-1].threads, 0, 0, runs,
                                                              states[-1].lost_workers, states[-1].retried)
    assert [s.done for s in states] == sorted(s.done for s in states)


def test_worker_processes_report_their_runs(tmp_path):
    study = study_from_dict(tomllib.loads(PAPER_SIZED), runs=2)
    seen = Recorder()
    out = reproduce(study, out_dir=tmp_path, workers=2, report=False, progress=seen)
    _check_counts(seen.states, out.ran)   # the brute-force run too: a task of the pool
    assert {(s.workers, s.threads) for s in seen.states} == {(2, 2)}
    assert any(s.running == 2 for s in seen.states) and not any(s.lost_workers for s in seen.states)


def test_a_dask_worker_lost_mid_study_is_seen_and_its_run_run_again(tmp_path, monkeypatch):
    from distributed import Client, LocalCluster

    monkeypatch.setattr(study_reproduce, "POLL_S", 0.05)
    study = study_from_dict(tomllib.loads(PAPER_SIZED), runs=2)
    reproduce(study, out_dir=tmp_path / "local", report=False)
    seen, killed = Recorder(), {}

    def kill_a_busy_worker(address):
        """SIGKILL a worker in the middle of a run that the study's watch has seen running on it."""
        with Client(address, set_as_default=False) as client:
            pids = client.run(os.getpid)
            t0 = time.monotonic()
            while time.monotonic() - t0 < 120:
                busy = {w: set(keys) for w, keys in client.processing().items() if keys}
                if busy and seen.states and seen.states[-1].done >= 1:
                    worker, keys = next(iter(busy.items()))
                    looks = len(seen.states)
                    while len(seen.states) < looks + 2 and time.monotonic() - t0 < 120:
                        time.sleep(0.01)   # the watch looks twice meanwhile
                    if keys & set(client.processing().get(worker, ())):
                        killed["worker"] = worker
                        os.kill(pids[worker], signal.SIGKILL)
                        return
                time.sleep(0.01)

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        killer = threading.Thread(target=kill_a_busy_worker, args=(cluster.scheduler_address,))
        killer.start()
        out = reproduce(study, out_dir=tmp_path / "dask", dask=cluster.scheduler_address, report=False,
                        progress=seen)
        killer.join()
    if "worker" not in killed:
        pytest.skip("the study finished before a worker could be killed")
    _check_counts(seen.states, out.ran)
    assert (seen.states[0].workers, seen.states[0].threads) == (2, 2)
    last = seen.states[-1]   # (the LocalCluster's nanny starts a new worker in the lost one's place)
    assert last.lost_workers == 1 and last.retried >= 1
    first_lost = next(s for s in seen.states if s.lost_workers)
    assert first_lost.retried >= 1 and first_lost.done < out.ran
    assert _rows(tmp_path / "dask" / "results.sqlite", "killtest") == _rows(tmp_path / "local" / "results.sqlite",
                                                                             "killtest")


def test_the_bars_show_the_workers_at_80_columns():
    console = Console(file=io.StringIO(), width=80, force_terminal=True, color_system=None)
    display = ProgressDisplay(bars=True, console=console, info=True)
    bars = StudyBars(display)
    with display:
        bars.cluster(ClusterState(2, 2, 2, 5, 0))
        bars.cluster(ClusterState(2, 2, 2, 3, 2))
        bars.cluster(ClusterState(1, 1, 1, 2, 4, lost_workers=1, retried=1))
        out = Console(file=io.StringIO(), width=80, force_terminal=True, color_system=None)
        out.print(display.renderable())
    row = [line for line in out.file.getvalue().splitlines() if line.strip()][0]
    assert len(row) <= 80 and row.startswith("1 worker, 1 thread") and "1 running" in row and "4/7" in row
    news = [ANSI.sub("", line).strip() for line in console.file.getvalue().splitlines() if "workers:" in line]
    assert news[0] == "workers: 2 workers, 2 threads · 2 running, 5 queued, 0 done"
    assert "1 worker lost, 1 run run again" in news[-1] and len(news) == 2   # news only when the workers change
