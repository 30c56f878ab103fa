"""`uhex reproduce`: run (or resume) the paper's study, store every run, write the report.

    uhex reproduce                      # the full study into ./uhex-results
    uhex reproduce --quick              # a tiny version (CI, a first look)
    uhex reproduce --runs 5 --out DIR   # 5 repetitions per group
    uhex reproduce --formulation paper  # only the experiments under the paper's sampled problem

Ctrl-C (or a kill) leaves the store consistent; the same command resumes.
"""
from __future__ import annotations

import sys
from pathlib import Path

from ..study.progress import StudyProgress
from ..validate import whole_number
from .common import add_model_option, model_from_args
from .progress import ProgressDisplay


def add_parser(sub) -> None:
    p = sub.add_parser("reproduce", help="run (or resume) the paper's study and write the report",
                       description="Run every run of the study that the results store does not hold yet "
                                   "(each with its own derived seed), then write DIR/report.md, DIR/report.html "
                                   "and figures from the store. Interrupted runs resume where they stopped.")
    p.add_argument("--out", metavar="DIR", default="uhex-results",
                   help="output folder: store, report, figures (default ./uhex-results)")
    p.add_argument("--db", metavar="FILE", help="results store (default DIR/results.sqlite)")
    p.add_argument("--study", metavar="FILE", help="study definition (TOML); default: the paper's, shipped")
    p.add_argument("--runs", metavar="N", help="repetitions per group (brute force stays at one run)")
    p.add_argument("--quick", action="store_true",
                   help="the tiny variant of the study (few runs, small populations, coarse brute force)")
    p.add_argument("--seed", metavar="N", help="study seed (another seed is stored as another study)")
    p.add_argument("--formulation", metavar="NAME",
                   help="run only the experiments under this formulation (default: every one the study lists, "
                        "paper and certified for the shipped study)")
    p.add_argument("--workers", metavar="N", default="1",
                   help="worker processes for the runs (default 1: in order, in this process)")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="run every run as a task on this Dask scheduler (tcp://HOST:8786); same stored results")
    p.add_argument("--no-progress", action="store_true", help="no progress display on stderr")
    add_model_option(p)
    p.set_defaults(run=run)


def _optional_int(text, what: str, minimum: int) -> int | None:
    return None if text is None else whole_number(text, what, minimum)


def run(args) -> int:
    from ..study.definitions import load_study
    from ..study.reproduce import print_where, reproduce

    study = load_study(args.study, runs=_optional_int(args.runs, "--runs", 1), quick=args.quick,
                       seed=_optional_int(args.seed, "--seed", 0))
    if args.formulation is not None:
        study = study.only(args.formulation)
    model = model_from_args(args)
    workers = _optional_int(args.workers, "--workers", 1)
    display = ProgressDisplay(bars=False if args.no_progress else None, info=True)
    try:
        with display:
            outcome = reproduce(study, out_dir=Path(args.out), db=args.db, model=model, workers=workers,
                                dask=args.dask, progress=None if args.no_progress else StudyBars(display))
    except KeyboardInterrupt:
        print("uhex: interrupted; every completed run is stored: run the same command again to resume",
              file=sys.stderr)
        return 130
    print(f"study {outcome.study}: {outcome.planned} runs ({outcome.stored_before} were stored, "
          f"{outcome.ran} ran now) in {outcome.wall_time_s:.1f} s")
    print_where(outcome)
    return 0


class StudyBars(StudyProgress):
    """The study's progress drawn on a :class:`ProgressDisplay`: a bar per experiment, one per run,
    and, with ``--workers``/``--dask``, one for the workers (its label: workers and threads;
    its text: runs running and queued; its count: runs done).  A change of the workers (the
    first look, a worker lost and its runs run again) is also a line of news, so it shows
    without a terminal too."""

    def __init__(self, display: ProgressDisplay):
        self.display = display
        self._experiments: dict = {}
        self._runs: dict = {}
        self._cluster = None
        self.cluster_states: list = []   # every state heard, in order

    def cluster(self, state) -> None:
        last = self.cluster_states[-1] if self.cluster_states else None
        self.cluster_states.append(state)
        total = state.running + state.queued + state.done
        if self._cluster is None:
            self._cluster = self.display.add("workers", total=total)
        self.display.update(self._cluster, completed=state.done, total=total, info=state.tasks(),
                            label=state.machines())
        if last is None or (last.workers, last.threads, last.lost_workers) != (state.workers, state.threads,
                                                                                state.lost_workers):
            self.display.print(f"  workers: {state.describe()}")

    def message(self, text: str) -> None:
        self.display.print(text)

    def experiment(self, key: str, title: str, total: int, done: int) -> None:
        self._experiments[key] = self.display.add(title, total=total, completed=done)

    def run_started(self, run):
        if not self.display.bars:
            return None
        task = self._runs[run.key] = self.display.add(f"  {run.group} #{run.repetition + 1}")
        self.display.update(task, info=f"seed {run.seed}")
        return self.display.callback(task)

    def run_finished(self, run) -> None:
        self.display.remove(self._runs.pop(run.key, None))
        self.display.advance(self._experiments.get(run.experiment))

    def advance(self, key: str) -> None:
        self.display.advance(self._experiments.get(key))
