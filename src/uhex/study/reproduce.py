"""Run (or resume) a study into the results store, then write the report.

Every planned run (:meth:`uhex.study.definitions.Study.plan`) that the store does not hold
yet is run with its own seed and stored in its own transaction.  A process stopped at any
moment (Ctrl-C, ``kill -9``, a crash) leaves the store with complete runs only; running the
same command again skips them and runs the rest.  A stored run whose planned definition
(algorithm, settings, seed, space) differs from the current plan is refused with a message
rather than mixed in.  Brute force keeps a checkpoint under ``DIR/checkpoints/`` while it
runs, so an interrupted brute-force run resumes part-way.  One process at a time works on a
store (:mod:`uhex.study.lock`); a second one is refused before it does anything.

The compiled kernel is warmed up (:func:`uhex.backend.warm_up`) before the first timed run,
in this process and in every worker process, and the certified check's kernels
(:func:`uhex.certify.warm_up`) before the first certified run, so no run's time includes
compilation.  With worker processes, the first task of the pool compiles the certified
kernels while the other workers run the paper's runs.
"""
from __future__ import annotations

import dataclasses
import functools
import json
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ..errors import UhexError
from ..model import ModelConstants, load_model, model_to_toml
from ..optimisers.result import RunResult
from ..validate import whole_number
from .checkpoints import checkpoint_for, drop_checkpoint, drop_checkpoint_folder
from .cluster import POLL_S, DaskWatch, PoolWatch
from .definitions import PlannedRun, Study
from .lock import StoreLock
from .progress import StudyProgress
from .sections import run_unit, units
from .store import DEFAULT_DB_NAME, DuplicateRunError, ResultStore, machine_description, software_versions
from .tasks import Job, dask_client, run_on

#: A brute-force grid of at most this many designs is one task of the study's pool (on one
#: worker, beside the other runs: 360,000 designs take a few seconds); a larger one runs
#: afterwards on every worker.
POOL_GRID_MAX = 2_000_000

#: ``runner(algorithm, space, model, seed, *, pop_size, n_gen, progress, **params) -> RunResult``
Runner = Callable[..., RunResult]


def default_runner() -> Runner:
    from ..optimisers.runner import run_optimizer

    return run_optimizer


def model_hash(model: ModelConstants) -> str:
    from ..optimisers.checkpoint import model_fingerprint

    return model_fingerprint(model)


def execute(run: PlannedRun, model: ModelConstants, runner: Runner | None = None, *, progress=None,
            workers: int = 1, checkpoint: Path | None = None) -> RunResult:
    """One planned run with the optimiser runner, under its experiment's formulation."""
    runner = runner or default_runner()
    settings = {**run.settings, "formulation": run.formulation}
    if run.algorithm == "bruteforce":
        resume = {} if checkpoint is None else {"checkpoint": str(checkpoint)}
        return runner("bruteforce", run.space, model, run.seed, progress=progress, workers=max(1, int(workers)),
                      **resume, **settings)
    pop_size = settings.pop("pop_size")
    n_gen = settings.pop("n_gen")
    return runner(run.algorithm, run.space, model, run.seed, pop_size=pop_size, n_gen=n_gen, progress=progress,
                  **settings)


_warm: set[str] = set()   # the kernels this process has compiled or loaded: "sampled", "certified"


def _warm_up(model: ModelConstants, formulation: str | None = None) -> None:
    """Compile (or load) the sampled kernel, and for a certified ``formulation`` the certified
    check's kernels, once per process, outside every timed run."""
    if "sampled" not in _warm:
        from ..backend import warm_up

        warm_up(model)
        _warm.add("sampled")
    if formulation is not None and _is_certified(formulation):
        _warm_up_certified(model)


def _warm_up_certified(model: ModelConstants) -> None:
    """The certified check's kernels (and the sampled one), once per process; processes that start
    together compile them once (:func:`uhex.workers.compile_lock`), the others load them."""
    if "certified" not in _warm:
        from ..certify import warm_up

        warm_up(model)
        _warm.update(("certified", "sampled"))


@functools.lru_cache(maxsize=None)
def _is_certified(formulation: str) -> bool:
    """Whether the formulation ``formulation`` (a name or FILE:NAME) is a certified one (read once)."""
    from ..problem.formulation import load_formulation

    return load_formulation(formulation).certified


def _execute_in_worker(run: PlannedRun, model: ModelConstants, checkpoint: Path | None = None) -> dict:
    """Process-pool (or Dask) entry point (the default runner; brute force in this process)."""
    _warm_up(model, run.formulation)
    return execute(run, model, checkpoint=checkpoint).to_dict()


@dataclass
class Outcome:
    study: str
    db: Path
    planned: int
    stored_before: int
    ran: int
    report: dict = field(default_factory=dict)   # name → path of what the report wrote
    wall_time_s: float = 0.0


@dataclass
class _Session:
    """Everything the runs of one reproduce call share."""

    study: Study
    plan: list[PlannedRun]
    store: ResultStore
    model: ModelConstants
    runner: Runner | None          # None: the default runner (and the kernel is warmed up)
    progress: StudyProgress
    workers: int
    out_dir: Path
    versions: dict
    machine: dict
    dask: str | None = None        # a Dask scheduler's address: every run is a task on its cluster
    ran: int = 0

    def keep(self, run: PlannedRun, result: RunResult) -> None:
        """Store a finished run (a copy stored meanwhile by another process is kept instead)."""
        if result.seed != run.seed:  # brute force ignores its seed: record the planned one
            result = dataclasses.replace(result, seed=run.seed)
        try:
            self.store.put_run(self.study.name, run.experiment, run.group, run.repetition, result,
                               definition=run.definition(), space=run.space.as_dict(), versions=self.versions,
                               machine=self.machine)
            self.ran += 1
        except DuplicateRunError:
            pass
        self.progress.run_finished(run)


def check_plan(store: ResultStore, study: Study, plan: list[PlannedRun]) -> set:
    """Keys already stored; refuses stored runs that another definition produced."""
    stored = store.stored_definitions(study.name)
    for run in plan:
        have = stored.get(run.key)
        if have is None:
            continue
        want = json.loads(json.dumps(run.definition()))
        if have != want:
            diff = sorted(k for k in want if have.get(k) != want[k])
            raise UhexError(
                f"the store {str(store.path)!r} holds run {run.experiment}/{run.group}/{run.repetition} of study "
                f"{study.name!r} with a different {', '.join(diff) or 'definition'}; the study file changed "
                "under the same name — give another --out/--db, or rename the study")
    return set(stored)


def check_sections(store: ResultStore, study: Study) -> None:
    """Refuses stored units of the study's sections that another definition produced (before any work)."""
    for section in study.sections:
        stored = store.units(study.name, section.key)
        for u in units(section, study.seed):
            if u.key in stored and stored[u.key][0] != json.loads(json.dumps(u.definition)):
                raise UhexError(f"the store {str(store.path)!r} holds unit {u.key!r} of section {section.key!r} with "
                                "a different definition; the study file changed under the same name — give "
                                "another --out/--db, or rename the study")


def output_folder(out_dir: Path) -> Path:
    """Create ``out_dir`` (and its parents) if needed and check that files can be written in it."""
    if out_dir.exists() and not out_dir.is_dir():
        raise UhexError(f"the output folder {str(out_dir)!r} is a file; give a folder with --out")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out_dir):
            pass
    except OSError as exc:
        raise UhexError(f"cannot write in the output folder {str(out_dir)!r}: {exc.strerror}") from None
    return out_dir


def reproduce(study: Study, *, out_dir: str | Path = "uhex-results", db: str | Path | None = None,
              model: ModelConstants | None = None, runner: Runner | None = None, workers: int = 1,
              dask: str | None = None, progress: StudyProgress | None = None, report: bool = True) -> Outcome:
    """Run the study's missing runs into the store at ``db`` (default ``out_dir/results.sqlite``)
    and write the report into ``out_dir``.

    ``workers=N`` runs the evolutionary runs on N local processes; ``dask`` (a scheduler
    address) runs every run as a task on that cluster, with the default runner.  Either way
    the store gets the same rows as in order here (timings aside).  ``progress`` hears what
    happens (default: nothing).
    """
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    workers = whole_number(workers, "--workers", minimum=1)
    if dask is not None and workers != 1:
        raise UhexError("--workers and --dask exclude each other (the Dask cluster's workers do the work)")
    progress = progress if isinstance(progress, StudyProgress) else StudyProgress()
    if db is not None:
        db = ResultStore.check_path(db)   # before the output folder is made: a bad --db leaves nothing
    model = model if model is not None else load_model()
    output_folder(out_dir)
    db = Path(db) if db is not None else out_dir / DEFAULT_DB_NAME
    plan = study.plan()
    planned = len(plan) + sum(len(units(sec, study.seed)) for sec in study.sections)
    with StoreLock(db), ResultStore(db) as store:
        store.register_study(study.name, study.seed, study.variant, study.as_dict(), model_to_toml(model),
                             model_hash(model))
        done = check_plan(store, study, plan)
        check_sections(store, study)
        stored_before = sum(r.key in done for r in plan)
        todo = [r for r in plan if r.key not in done]
        progress.message(f"uhex reproduce: study {study.name!r} ({study.variant}): {len(plan)} runs, "
                         f"{stored_before} already stored, {len(todo)} to run; store {db}")
        session = _Session(study, plan, store, model, runner, progress, workers, out_dir, software_versions(),
                           machine_description(), dask)
        for e in study.experiments:
            progress.experiment(e.key, e.title, sum(r.experiment == e.key for r in plan),
                                sum(r.experiment == e.key and r.key in done for r in plan))
        units_before, unit_jobs = _section_jobs(session)
        if dask is not None and (todo or unit_jobs):
            _run_dask(session, todo, unit_jobs)
        elif workers > 1 and len([r for r in todo if _in_pool(r)]) + len(unit_jobs) > 1:
            _run_pool(session, todo, unit_jobs)
        else:
            _run_serial(session, todo)
            _run_here(session, unit_jobs)
        outcome = Outcome(study.name, db, planned, stored_before + units_before, session.ran)
        if report:
            from .report import build_report

            progress.message("uhex reproduce: writing the report")
            outcome.report = build_report(store, study.name, out_dir, second_process=workers > 1)
    outcome.wall_time_s = time.perf_counter() - t0
    return outcome


def _run_serial(s: _Session, todo: list[PlannedRun]) -> None:
    """The runs in ``todo``, in order, in this process (brute force with ``s.workers`` processes)."""
    for exp in s.study.experiments:
        pending = [r for r in todo if r.experiment == exp.key]
        if not pending:
            continue
        s.progress.message(f"  {exp.key}: {len(pending)} runs to run")
        for run in pending:
            ck = checkpoint_for(s.out_dir, s.study.name, run)
            if s.runner is None:
                _warm_up(s.model, run.formulation)
            callback = s.progress.run_started(run)
            s.keep(run, execute(run, s.model, s.runner, progress=callback, workers=s.workers, checkpoint=ck))
            drop_checkpoint(ck)
        s.progress.message(f"  {exp.key}: done")
    drop_checkpoint_folder(s.out_dir)


def _run_job(s: _Session, run: PlannedRun, checkpoint: bool = False) -> Job:
    """An experiment's run as a job for the executor, stored as :meth:`_Session.keep` stores it;
    ``checkpoint``: a brute-force run keeps its checkpoint (a worker on this machine)."""
    ck = checkpoint_for(s.out_dir, s.study.name, run) if checkpoint else None

    def keep(result: dict) -> None:
        s.keep(run, RunResult.from_dict(result))
        drop_checkpoint(ck)
    return Job(_execute_in_worker, (run, s.model, ck), keep, run.experiment)


def _run_unit_in_worker(section, unit, model) -> dict:
    """Process-pool (or Dask) entry point for a study section's unit."""
    _warm_up(model, unit.definition["formulation"])
    return run_unit(section, unit, model)


def _section_jobs(s: _Session) -> tuple[int, list[Job]]:
    """(units stored before, a job for each missing unit of each study section, in order); each
    job stores its unit in its own transaction as it finishes (:mod:`uhex.study.sections`)."""
    before, jobs = 0, []
    for section in s.study.sections:
        plan = units(section, s.study.seed)
        stored = s.store.units(s.study.name, section.key)
        todo = [u for u in plan if u.key not in stored]
        before += len(plan) - len(todo)
        s.progress.experiment(section.key, section.title, len(plan), len(plan) - len(todo))
        jobs += [Job(_run_unit_in_worker, (section, u, s.model), functools.partial(_keep_unit, s, section, u),
                     section.key) for u in todo]
    return before, jobs


def _keep_unit(s: _Session, section, unit, result: dict) -> None:
    try:
        s.store.put_unit(s.study.name, section.key, unit.key, unit.definition, result)
        s.ran += 1
    except DuplicateRunError:
        pass   # stored meanwhile by another process
    s.progress.advance(section.key)


def _run_here(s: _Session, jobs: list[Job]) -> None:
    """``jobs`` in order, in this process (the sections' units without ``--workers`` or ``--dask``)."""
    for key in dict.fromkeys(j.key for j in jobs):
        s.progress.message(f"  section {key}: {sum(j.key == key for j in jobs)} runs to run")
        for job in (j for j in jobs if j.key == key):
            job.keep(job.fn(*job.args))


def _in_pool(run: PlannedRun) -> bool:
    """Whether a run is a task of the study's pool: not a brute-force grid of over POOL_GRID_MAX designs."""
    from ..optimisers.grid import grid_size

    if run.algorithm != "bruteforce":
        return True
    return grid_size(run.space, **{k: v for k, v in run.settings.items() if k == "step"}) <= POOL_GRID_MAX


def _run_pool(s: _Session, todo: list[PlannedRun], unit_jobs: list[Job]) -> None:
    """The runs, the paper formulation's first (they keep the other workers busy while one compiles
    the certified kernels), then the sections' units, in a pool of spawned workers (the default
    runner, the kernels on each one's share of the cores); brute force over a grid of over
    POOL_GRID_MAX designs runs afterwards here, with ``s.workers`` processes of its own."""
    pooled = sorted((r for r in todo if _in_pool(r)), key=lambda r: _is_certified(r.formulation))
    after = [r for r in todo if not _in_pool(r)]
    s.progress.message(f"  {len(pooled)} experiment runs and {len(unit_jobs)} section runs on {s.workers} worker "
                       "processes")
    pool = study_pool(s.workers)
    if any(_is_certified(r.formulation) for r in pooled) or any(_is_certified(j.args[1].definition["formulation"])
                                                                for j in unit_jobs):
        # First in the queue: one worker compiles the certified kernels while the others run the
        # paper's runs; the others load them when their first certified run comes.
        pool.submit(_warm_up_certified, s.model)
    run_on(pool, [_run_job(s, r, checkpoint=True) for r in pooled] + unit_jobs, PoolWatch(s.workers),
           s.progress.cluster, POLL_S)
    drop_checkpoint_folder(s.out_dir)
    if after:
        _run_serial(s, after)


def study_pool(workers: int):
    """The study's ``workers`` spawned processes, each running its kernels on its share of the cores."""
    from ..backend import set_threads
    from ..workers import cores_each, process_pool

    return process_pool(workers, initializer=set_threads, initargs=(cores_each(workers),))


def _run_dask(s: _Session, todo: list[PlannedRun], unit_jobs: list[Job]) -> None:
    """Every run, and every study section's unit, as a task on the Dask cluster at ``s.dask``
    (a lost worker's task is run again: each is a pure function of its seed)."""
    with dask_client(s.dask) as client:
        threads = sum(client.nthreads().values())
        s.progress.message(f"  {len(todo) + len(unit_jobs)} runs as tasks on the Dask cluster at {s.dask} "
                           f"({len(client.nthreads())} workers, {threads} threads)")
        run_on(client.get_executor(pure=False, retries=3), [_run_job(s, r) for r in todo] + unit_jobs,
               DaskWatch(client), s.progress.cluster, POLL_S)


def print_where(outcome: Outcome, stream=None) -> None:
    stream = stream or sys.stdout
    for name in ("html", "markdown"):
        if name in outcome.report:
            print(f"{name}: {outcome.report[name]}", file=stream)
    print(f"store: {outcome.db}", file=stream)
