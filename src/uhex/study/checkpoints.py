"""Brute-force runs' checkpoints under ``DIR/checkpoints/``: one file per planned run while it
runs (:mod:`uhex.optimisers.checkpoint`), so that an interrupted study resumes a grid part-way;
removed once the run is stored."""
from __future__ import annotations

from pathlib import Path

from .definitions import PlannedRun

FOLDER = "checkpoints"


def checkpoint_path(checkpoint_dir: Path, study: str, run: PlannedRun) -> Path:
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in f"{study}__{run.experiment}__{run.group}")
    return checkpoint_dir / f"{safe}__{run.repetition}.ckpt"


def checkpoint_for(out_dir: Path, study: str, run: PlannedRun) -> Path | None:
    """A brute-force run's checkpoint file (its folder made); None for other runs."""
    if run.algorithm != "bruteforce":
        return None
    (out_dir / FOLDER).mkdir(exist_ok=True)
    return checkpoint_path(out_dir / FOLDER, study, run)


def drop_checkpoint(ck: Path | None) -> None:
    """A stored brute-force run's checkpoint removed (None: not a brute-force run)."""
    if ck is None:
        return
    for p in (ck, ck.with_name(ck.name + ".lock")):
        p.unlink(missing_ok=True)


def drop_checkpoint_folder(out_dir: Path) -> None:
    """``DIR/checkpoints/`` removed once its runs are done, if they left nothing in it."""
    try:
        (out_dir / FOLDER).rmdir()
    except OSError:
        pass   # absent, or not empty: an interrupted run's checkpoint is still in it
