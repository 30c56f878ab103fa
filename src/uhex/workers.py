"""Local worker processes that end when their parent dies.

:func:`process_pool` is the one way uhex starts a pool of worker processes (the brute
force's ranges, the study's evolutionary runs).  Workers are started with ``spawn`` (the
compiled kernel's OpenMP runtime is not fork-safe), and each one, before anything else,
arms a parent-death mechanism, so that a parent killed with ``kill -9`` (which cannot run
any clean-up) does not leave idle workers behind — nor the resource tracker, which exits
when the last process holding its pipe is gone:

- on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)``: the kernel kills the worker the moment
  the parent thread that started it ends;
- elsewhere (or if ``prctl`` is refused), a daemon thread in the worker that checks every
  :data:`WATCHDOG_INTERVAL_S` seconds whether its parent is still its parent.

:func:`compile_lock` lets processes that start together compile numba's kernels once: the
first one compiles them and writes numba's cache, the others wait and then load it.
"""
from __future__ import annotations

import hashlib
import os
import signal
import sys
import tempfile
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path

#: Seconds between two looks of the fallback watchdog at the parent's pid.
WATCHDOG_INTERVAL_S = 0.5
_PR_SET_PDEATHSIG = 1   # from <linux/prctl.h>


class WorkerPool(ProcessPoolExecutor):
    """A ``ProcessPoolExecutor`` whose workers die with the parent (see the module)."""

    def terminate(self) -> None:
        """Stop the running tasks now (SIGTERM to every worker), e.g. on Ctrl-C."""
        for p in list((self._processes or {}).values()):
            if p.is_alive():
                p.terminate()


def cores_each(workers: int) -> int:
    """Kernel threads for each of ``workers`` processes sharing this machine's cores (at least 1).

    numba's compiled kernels start one thread per core by default; ``workers`` processes doing
    so at once oversubscribe the cores (on 2 cores, two processes running certified GA and BB-BC
    runs with 2 threads each took 1.5–1.7 times as long as with 1 each).
    """
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return max(1, cores // max(1, int(workers)))


def process_pool(max_workers: int, initializer=None, initargs: tuple = ()) -> WorkerPool:
    """A pool of ``max_workers`` spawned processes that end when this process dies.

    ``initializer(*initargs)`` runs in each worker after the parent-death mechanism is armed.
    """
    import multiprocessing as mp

    return WorkerPool(max_workers=max_workers, mp_context=mp.get_context("spawn"), initializer=_init_worker,
                      initargs=(os.getpid(), initializer, tuple(initargs)))


def _init_worker(parent_pid: int, initializer, initargs: tuple) -> None:
    die_with_parent(parent_pid)
    if initializer is not None:
        initializer(*initargs)


def die_with_parent(parent_pid: int) -> str:
    """Make this process end when ``parent_pid`` does; returns the mechanism ("prctl" or "watchdog")."""
    how = "prctl" if _arm_pdeathsig() else "watchdog"
    if how == "watchdog":
        threading.Thread(target=_watch, args=(parent_pid,), name="uhex-parent-watchdog", daemon=True).start()
    if os.getppid() != parent_pid:   # the parent died before the mechanism was armed
        os._exit(1)
    return how


def _arm_pdeathsig() -> bool:
    """Ask Linux to SIGKILL this process when its parent ends (False where that is not possible)."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    except OSError:
        return False
    return libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0


def _watch(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(WATCHDOG_INTERVAL_S)
    os._exit(1)


@contextmanager
def compile_lock(name: str):
    """Hold the lock ``name`` of this machine, user, installation and numba cache while compiling.

    Compiling the certified check's kernels takes about a minute on a fresh installation; two
    processes that start at once (a study's workers) would each compile them.  Under this lock
    the second one waits until the first has written numba's cache, then loads it in well
    under a second.  The lock is an ``flock`` on a file in the temporary directory: it ends
    with its holder, even one killed with ``kill -9``.  Where that is not possible (no
    ``fcntl``, the file cannot be opened) it is a no-op, and each process compiles alone.
    """
    try:
        import fcntl

        handle = open(_lock_path(name), "a+b")
    except (ImportError, OSError):
        yield
        return
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _lock_path(name: str) -> Path:
    """The lock file of :func:`compile_lock`: one per lock name, user, uhex installation and numba cache directory."""
    import numba

    user = os.getuid() if hasattr(os, "getuid") else os.environ.get("USERNAME", "")
    where = f"{Path(__file__).resolve().parent}|{numba.config.CACHE_DIR}|{user}"
    return Path(tempfile.gettempdir()) / f"uhex-{name}-{hashlib.sha1(where.encode()).hexdigest()[:12]}.lock"
