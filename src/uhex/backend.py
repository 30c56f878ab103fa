"""The evaluator of designs, and which implementation runs it: the compiled kernel or the numpy reference.

:func:`evaluate` is the one entry point for evaluating designs (``from uhex import evaluate``).
This module sits above both :mod:`uhex.model` (the numpy reference, which knows nothing of
the kernel) and :mod:`uhex.kernel` (the compiled path, which reads the model's definitions).

``auto`` picks numba when it imports, numpy otherwise; the environment variable
``UHEX_BACKEND=numpy|numba`` overrides ``auto``.  Both return the same
:class:`uhex.model.Evaluation`, equal to rounding (typically 1e-15 relative, at most
≈1e-11 near singular poses; the tests hold them to 1e-9) with identical flags.

The clearance penetration (``with_clearance``, or a model whose clearance is a
constraint) is computed on the numpy path only: such calls fall back to it whole.
"""
from __future__ import annotations

import os

import numpy as np

from .errors import UhexError
from .model.constants import ModelConstants, load_model
from .model.design import as_designs
from .model.evaluation import Evaluation, evaluate_numpy, evaluate_numpy_fingers
from .model.sweep import sweep_poses

BACKENDS = ("numpy", "numba")
ENV_VAR = "UHEX_BACKEND"

_kernel = None          # the imported numba_kernel module, once loaded
_kernel_error = None    # why it could not be loaded


class BackendError(UhexError):
    """An unknown backend name, or one that is not available here."""


def _load_kernel():
    """Import the compiled kernel lazily (importing numba costs ~0.5 s); None if unavailable."""
    global _kernel, _kernel_error
    if _kernel is None and _kernel_error is None:
        try:
            from .kernel import numba_kernel
        except ImportError as exc:  # numba missing, or built against another numpy
            _kernel_error = exc
        else:
            _kernel = numba_kernel
    return _kernel


def available_backends() -> tuple[str, ...]:
    """The backends that can run here, the reference first."""
    return ("numpy", "numba") if _load_kernel() is not None else ("numpy",)


def resolve_backend(backend: str = "auto") -> str:
    """The backend a call with ``backend`` runs on ("auto" honours ``UHEX_BACKEND``)."""
    if backend == "auto":
        backend = os.environ.get(ENV_VAR, "").strip().lower() or "auto"
        if backend == "auto":
            return "numba" if _load_kernel() is not None else "numpy"
        where = f"{ENV_VAR}={backend!r}"
    else:
        where = f"backend {backend!r}"
    if backend not in BACKENDS:
        raise BackendError(f"unknown {where} (expected one of auto, {', '.join(BACKENDS)})")
    if backend == "numba" and _load_kernel() is None:
        raise BackendError(f"{where} is not available: {_kernel_error}")
    return backend


def set_threads(n: int) -> int:
    """Run the kernel on ``n`` threads (numba.set_num_threads); returns the previous count."""
    if _load_kernel() is None:
        return 1
    import numba

    previous = numba.get_num_threads()
    numba.set_num_threads(int(n))
    return previous


def get_threads() -> int:
    """The number of threads the kernel runs on (1 without numba)."""
    if _load_kernel() is None:
        return 1
    import numba

    return numba.get_num_threads()


def warm_up(model: ModelConstants | None = None) -> float:
    """Compile (or load from numba's cache) the kernel (and the ``size`` objective's loop, and
    the compiled construction of the linkage's points) now;
    seconds it took, 0 without numba.

    Not needed for correctness: the first kernel call does it anyway.  Call it before
    timing, or in each worker process before the first batch.
    """
    if _load_kernel() is None:
        return 0.0
    import time

    from .model.design import published_designs
    from .workers import compile_lock

    t0 = time.perf_counter()
    model = model or load_model()
    with compile_lock("sampled-kernels"):   # processes that start together compile them once
        evaluate_kernel(published_designs(), model)
        standoff = compiled_standoff()     # and the size objective's loop
        if standoff is not None:
            standoff(np.zeros((1, 1, 1, 2)), *np.zeros((3, 1, 1, 2)))
            linkage_points(published_designs(), sweep_poses(model)[:1], model)
    return time.perf_counter() - t0


def compiled_standoff():
    """The compiled ``size`` loop (:func:`uhex.kernel.numba_standoff.worst_standoff`, the numpy
    path's bits) where the numba backend is in force, else None (the numpy path)."""
    if resolve_backend() != "numba":
        return None
    from .kernel.numba_standoff import worst_standoff

    return worst_standoff


def linkage_points(designs, poses, model: ModelConstants, lengths=None, *,
                   backend: str = "auto") -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Every point of the linkage at ``poses`` (P, 2) [rad] for designs (N, 9): name → (N, P, 2)
    mm, and whether each pose closes (N, P).  ``lengths``: optional per-design phalanx lengths
    (Lp, Lm), each (N,).  The compiled construction (:mod:`uhex.kernel.numba_linkage`, the numpy
    path's values) where ``backend`` resolves to numba, else
    :func:`uhex.model.linkage.construct` without derivatives."""
    designs = np.atleast_2d(np.asarray(designs, dtype=float))
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    one_geometry = all(np.ndim(v) == 0 for v in (*model.K, *model.O, *model.H, model.AH, model.Lp, model.Lm))
    if resolve_backend(backend) != "numba" or not one_geometry:   # (calibration: geometries over designs)
        from .model.linkage import construct

        link = construct(designs, poses, model, lengths=lengths, derivatives=False)
        return {k: v.value() for k, v in link.points.items()}, link.closed
    from .kernel.numba_linkage import POINTS, pose_table, positions

    n = len(designs)   # writable C arrays only (one compiled signature)
    Lp, Lm = (np.full(n, model.Lp), np.full(n, model.Lm)) if lengths is None else \
        (np.array(np.broadcast_to(np.asarray(x, dtype=float), (n,))) for x in lengths)
    out, closed = np.empty((n, len(poses), len(POINTS), 2)), np.empty((n, len(poses)), bool)
    positions(np.array(designs, order="C"), pose_table(poses), Lp, Lm, np.array([model.K, model.O, model.H], float),
              np.array(model.sigma, float), float(model.AH), out, closed)
    return {name: out[:, :, j, :] for j, name in enumerate(POINTS)}, closed


def evaluate_kernel(designs, model: ModelConstants) -> Evaluation:
    """The compiled path, without clearance (see :mod:`uhex.kernel.numba_kernel`); designs as for :func:`evaluate`."""
    k = _load_kernel()
    if k is None:
        raise BackendError(f"the numba kernel is not available: {_kernel_error}")
    return kernel_evaluation(k.run(as_designs(designs), sweep_poses(model), model))


def kernel_evaluation(outputs) -> Evaluation:
    """The :class:`Evaluation` of a compiled kernel's outputs ``(out_f, out_i)`` (columns OUT_F, OUT_I)."""
    k = _load_kernel()
    out_f, out_i = outputs
    cols, icols = np.ascontiguousarray(out_f.T), np.ascontiguousarray(out_i.T)
    f = {name: cols[c] for c, name in enumerate(k.OUT_F)}
    flags = {name: icols[c] for c, name in enumerate(k.OUT_I)}
    violation = f["violation"]
    return Evaluation(
        feasible=violation == 0.0, violation=violation, magnitude=f["magnitude"],
        tau_mcp=f["tau_mcp"], tau_pip=f["tau_pip"],
        closed_ok=flags["closed_ok"].astype(bool), sliders_ok=flags["sliders_ok"].astype(bool),
        ratio_ok=flags["ratio_ok"].astype(bool), first_failure=flags["first_failure"],
        c1_range=np.stack([f["c1_min"], f["c1_max"]], axis=1),
        c2_range=np.stack([f["c2_min"], f["c2_max"]], axis=1), stroke=f["stroke"],
        violation_parts={"closure": f["closure"], "sliders": f["sliders"], "ratio": f["ratio"]},
        penetration=None)


def evaluate(designs, model: ModelConstants | None = None, backend: str = "auto",
                     with_clearance: bool | None = None) -> Evaluation:
    """Evaluate an (N, 9) array of designs (or one 9-vector) over the model's sweep.

    Each link length must be a real, finite number within LENGTH_RANGE_MM (1e-3 … 1e4 mm);
    any other value or shape raises :class:`uhex.model.DesignError` (a ``ValueError``) with
    a one-line message, the same on both backends.  Within that range the violation is
    finite; the magnitude is NaN only where the closed pose does not close.

    ``backend``: "auto" (numba if importable, else numpy; ``UHEX_BACKEND`` overrides),
    "numba" or "numpy".  Clearance (``with_clearance``, default: the model's
    ``clearance.as_constraint``) always runs on the numpy path.
    """
    name = resolve_backend(backend)
    if model is None:
        model = load_model()
    if with_clearance is None:
        with_clearance = model.clearance.as_constraint
    if name == "numpy" or with_clearance:
        return evaluate_numpy(designs, model, with_clearance=with_clearance)
    return evaluate_kernel(designs, model)


def evaluate_fingers(designs, Lp, Lm, model: ModelConstants | None = None, backend: str = "auto",
                     with_clearance: bool | None = None) -> Evaluation:
    """Evaluate designs (N, 9) on every finger of phalanx lengths ``Lp``, ``Lm`` (F,): an
    :class:`Evaluation` whose arrays are (N, F, …); ``.finger(f)`` is finger f's, equal to
    :func:`evaluate` with a model holding that finger's lengths (the kernel: bit for bit).

    One call for all pairs (the fingers loop inside the kernel, or broadcast in numpy; the
    kernel evaluates each distinct Lp once); a population with its robust verdict is
    :mod:`uhex.model.fingers` (through the formulation).
    """
    name = resolve_backend(backend)
    if model is None:
        model = load_model()
    if with_clearance is None:
        with_clearance = model.clearance.as_constraint
    Lp = np.atleast_1d(np.asarray(Lp, dtype=float))
    if name == "numpy" or with_clearance:
        return evaluate_numpy_fingers(designs, Lp, Lm, model, with_clearance=with_clearance)
    k = _load_kernel()
    # The kernel sees a finger through Lp alone (no clearance): fingers of equal Lp share their rows.
    distinct, of = np.unique(Lp, return_inverse=True)
    ev = kernel_evaluation(k.run_fingers(as_designs(designs), sweep_poses(model), model, distinct))
    ev = ev.per_finger(len(distinct))
    return ev if np.array_equal(distinct, Lp) else ev.fingers(of)
