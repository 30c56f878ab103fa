"""The interface through which :func:`uhex.study.reproduce.reproduce` tells what it does."""
from __future__ import annotations

from .cluster import ClusterState
from .definitions import PlannedRun


class StudyProgress:
    """What :func:`reproduce` tells while it works.  This base tells nothing; the CLI draws it
    (``uhex.cli.progress``)."""

    def message(self, text: str) -> None:
        """A line of news (what runs, what is stored)."""

    def experiment(self, key: str, title: str, total: int, done: int) -> None:
        """An experiment with ``total`` planned runs, ``done`` of them stored."""

    def run_started(self, run: PlannedRun):
        """A run starts in this process; returns the optimiser's ``progress(done, total, best=None)`` or None."""
        return None

    def run_finished(self, run: PlannedRun) -> None:
        """A run is stored (or ended, in this process)."""

    def advance(self, key: str) -> None:
        """One unit of work of the experiment or section ``key`` is done."""

    def cluster(self, state: ClusterState) -> None:
        """What the workers do now (``--workers N`` or ``--dask``; every :data:`~.cluster.POLL_S` seconds)."""
