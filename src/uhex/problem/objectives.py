"""The objectives of multi-objective U-HEx design (issue 11), one registry entry each.

Each :class:`Objective` has a name, a direction (``max`` or ``min``), a unit, its
definition in words (``docs/pareto.md`` prints them) and a vectorised function of a
:class:`Sweep` — the designs' :class:`~uhex.model.Evaluation` from :func:`uhex.evaluate`
plus, only for objectives that need the joints' positions, the construction of the linkage
over the same sweep (:func:`uhex.backend.linkage_points`: compiled, or the numpy
:func:`uhex.model.linkage.construct`).

* ``magnitude`` — |τ| = √(τ_MCP² + τ_PIP²) at the closed pose (N·mm per N; maximise).
* ``stroke`` — max − min of l_OA over the sweep (mm; minimise).
* ``size`` — the largest distance of any linkage joint from the back line of the hand and
  finger over the sweep (mm; minimise); see :func:`standoff`.
* ``balance`` — |ln(τ_MCP/τ_PIP) − ln r*| at the closed pose (minimise), r* from
  ``data/objectives.toml``.

A value is NaN where it is undefined (the closed pose does not close, torques of opposite
sign); such a design is infeasible.  :func:`objective_values` is the one place that
computes objective values: the pymoo problem, the CLI and the tests all call it.
"""
from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from typing import Callable

import numpy as np

from ..backend import compiled_standoff, evaluate, linkage_points
from ..errors import UhexError
from ..model.clearance import _point_segment_distance
from ..model.constants import ModelConstants
from ..model.evaluation import Evaluation
from ..model.sweep import sweep_poses
from ..validate import is_real, parse_toml, read_toml

#: The joints whose stand-off ``size`` measures (every point of the linkage; M, P and T are the finger's).
LINKAGE_JOINTS = ("K", "O", "H", "B", "C", "D", "I", "E", "F", "J", "G", "A")


@dataclass(frozen=True)
class ObjectiveSettings:
    """The constants of the objectives (``data/objectives.toml``)."""

    r_star: float = 1.0           # target τ_MCP/τ_PIP of the torque balance
    stroke_limit: bool = False    # stroke ≤ stroke_max_mm as a constraint
    stroke_max_mm: float = 60.0

    def as_dict(self) -> dict:
        return {"r_star": self.r_star, "stroke_limit": self.stroke_limit, "stroke_max_mm": self.stroke_max_mm}


def load_settings(path=None) -> ObjectiveSettings:
    """The objectives' constants from ``path`` (TOML), default the shipped ``data/objectives.toml``."""
    if path is None:
        text = resources.files("uhex.problem.data").joinpath("objectives.toml").read_text(encoding="utf-8")
        doc, where = parse_toml(text, "objectives file (shipped)"), "shipped objectives file"
    else:
        doc, _ = read_toml(path, "objectives file")
        where = f"objectives file {str(path)!r}"
    known = {"r_star", "stroke_limit", "stroke_max_mm"}
    unknown = sorted(set(doc) - known)
    if unknown:
        raise UhexError(f"{where}: unknown key {unknown[0]!r} (expected {', '.join(sorted(known))})")
    s = ObjectiveSettings()
    r_star = doc.get("r_star", s.r_star)
    limit = doc.get("stroke_limit", s.stroke_limit)
    stroke_max = doc.get("stroke_max_mm", s.stroke_max_mm)
    if not (is_real(r_star) and r_star > 0):
        raise UhexError(f"{where}: r_star must be a positive number, got {r_star!r}")
    if not isinstance(limit, bool):
        raise UhexError(f"{where}: stroke_limit must be true or false, got {limit!r}")
    if not (is_real(stroke_max) and stroke_max > 0):
        raise UhexError(f"{where}: stroke_max_mm must be a positive length (mm), got {stroke_max!r}")
    return ObjectiveSettings(float(r_star), limit, float(stroke_max))


@dataclass
class Sweep:
    """What the objectives read: the evaluation of N designs and (when needed) their joints over the sweep."""

    designs: np.ndarray                       # (N, 9) mm
    evaluation: Evaluation
    joints: dict[str, np.ndarray] | None      # name → (N, P, 2) mm, NaN at poses that do not close
    finger: dict[str, np.ndarray] | None      # M, P, T → (N, P, 2)
    settings: ObjectiveSettings


def standoff(points: np.ndarray, finger: dict[str, np.ndarray]) -> np.ndarray:
    """Distance (mm) of points (..., 2) from the back line of the hand and finger.

    The back line is the polyline of the hand line y = 0 for x ≤ 0 (a half-line ending at
    the MCP centre M), the proximal phalanx axis M–P and the middle phalanx axis P–T; the
    distance is Euclidean (along the dorsal normal wherever the point lies over a phalanx or
    the hand).
    """
    x, y = points[..., 0], points[..., 1]
    hand = np.hypot(np.maximum(x, 0.0), y)
    prox = _point_segment_distance(points, finger["M"], finger["P"])
    mid = _point_segment_distance(points, finger["P"], finger["T"])
    return np.minimum.reduce([hand, prox, mid])


def _magnitude(s: Sweep) -> np.ndarray:
    return np.asarray(s.evaluation.magnitude, dtype=float)


def _stroke(s: Sweep) -> np.ndarray:
    return np.asarray(s.evaluation.stroke, dtype=float)


def _size(s: Sweep) -> np.ndarray:
    joints = np.stack(list(s.joints.values()), axis=2)                           # (N, P, joints, 2)
    compiled = compiled_standoff()   # the same bits, compiled (where the numba backend runs)
    if compiled is not None:
        return compiled(joints, s.finger["M"], s.finger["P"], s.finger["T"])
    d = standoff(joints, {k: v[:, :, None, :] for k, v in s.finger.items()})     # (N, P, joints)
    with np.errstate(invalid="ignore"):
        worst = np.nanmax(d.reshape(len(d), -1), axis=1, initial=-np.inf)
    return np.where(np.isfinite(worst), worst, np.nan)


def _balance(s: Sweep) -> np.ndarray:
    tm, tp = (np.asarray(v, dtype=float) for v in (s.evaluation.tau_mcp, s.evaluation.tau_pip))
    same_sign = tm * tp > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        value = np.abs(np.log(np.abs(tm)) - np.log(np.abs(tp)) - np.log(s.settings.r_star))
    return np.where(same_sign & np.isfinite(value), value, np.nan)


@dataclass(frozen=True)
class Objective:
    name: str
    direction: str                         # "max" or "min"
    unit: str
    definition: str
    compute: Callable[[Sweep], np.ndarray]
    needs_joints: bool = False

    @property
    def sign(self) -> float:
        """+1 to minimise, −1 to maximise: pymoo's F = sign · value."""
        return -1.0 if self.direction == "max" else 1.0


REGISTRY: tuple[Objective, ...] = (
    Objective("magnitude", "max", "N·mm per N",
              "|τ| = √(τ_MCP² + τ_PIP²) at the fully closed pose, for a 1 N actuator force", _magnitude),
    Objective("stroke", "min", "mm",
              "actuator stroke: max − min of l_OA over the sweep", _stroke),
    Objective("size", "min", "mm",
              "the largest distance of any linkage joint (K, O, H, B, C, D, I, E, F, J, G, A) from the back "
              "line of the hand and finger (y = 0 for x ≤ 0, then the phalanx axes M–P and P–T) over the sweep",
              _size, needs_joints=True),
    Objective("balance", "min", "—",
              "torque balance |ln(τ_MCP/τ_PIP) − ln r*| at the fully closed pose", _balance),
)
NAMES = tuple(o.name for o in REGISTRY)
_BY_NAME = {o.name: o for o in REGISTRY}


def parse_objectives(text) -> tuple[Objective, ...]:
    """``"magnitude,stroke,size"`` (or a sequence of names) → the objectives, in the given order."""
    names = [n.strip().lower() for n in (text.split(",") if isinstance(text, str) else text)]
    if not names or any(not n for n in names):
        raise UhexError(f"--objectives must be a comma-separated list of {', '.join(NAMES)}, got {text!r}")
    for n in names:
        if n not in _BY_NAME:
            raise UhexError(f"unknown objective {n!r} (expected {', '.join(NAMES)})")
    if len(set(names)) != len(names):
        raise UhexError(f"objective {next(n for n in names if names.count(n) > 1)!r} is given twice")
    if len(names) < 2:
        raise UhexError("multi-objective design needs at least two objectives "
                        f"(for |τ| alone use `uhex optimize`), got {', '.join(names)}")
    return tuple(_BY_NAME[n] for n in names)


def sweep_of(designs, model: ModelConstants, settings: ObjectiveSettings, *, joints: bool,
             backend: str | None = None, evaluation: Evaluation | None = None) -> Sweep:
    """Evaluate (N, 9) designs once (or take their ``evaluation``), and construct their joints if ``joints``."""
    designs = np.atleast_2d(np.asarray(designs, dtype=float))
    ev = evaluation if evaluation is not None else \
        evaluate(designs, model) if backend is None else evaluate(designs, model, backend=backend)
    pts = finger = None
    if joints:
        points, closed = linkage_points(designs, sweep_poses(model), model, backend=backend or "auto")
        value = {k: np.where(closed[..., None], v, np.nan) for k, v in points.items()}
        pts = {k: value[k] for k in LINKAGE_JOINTS}
        finger = {k: value[k] for k in ("M", "P", "T")}
    return Sweep(designs, ev, pts, finger, settings)


def objective_values(designs, objectives, model: ModelConstants, settings: ObjectiveSettings, *,
                     backend: str | None = None, evaluation: Evaluation | None = None,
                     rows=None) -> tuple[dict[str, np.ndarray], Evaluation]:
    """Each objective's value (its own direction and unit, NaN where undefined) and the evaluation
    (``evaluation``: the designs' own, already made).  ``rows`` (bool (N,)): compute the
    objectives that need the joints (``size``) for these designs only, NaN at the others (each
    design's value is its own, whichever designs are computed with it)."""
    s = sweep_of(designs, model, settings, joints=False, backend=backend, evaluation=evaluation)
    values = {o.name: o.compute(s) for o in objectives if not o.needs_joints}
    jointed = [o for o in objectives if o.needs_joints]
    if jointed:
        rows = np.ones(len(s.designs), bool) if rows is None else np.asarray(rows, dtype=bool)
        some = sweep_of(s.designs[rows], model, settings, joints=True, backend=backend,
                        evaluation=s.evaluation.take(rows)) if rows.any() else None
        for o in jointed:
            values[o.name] = np.full(len(s.designs), np.nan)
            if some is not None:
                values[o.name][rows] = o.compute(some)
    return {o.name: values[o.name] for o in objectives}, s.evaluation


def markdown_table() -> str:
    """The objective table of ``docs/pareto.md``."""
    rows = ["| name | direction | unit | definition |", "|---|---|---|---|"]
    rows += [f"| `{o.name}` | {'maximise' if o.direction == 'max' else 'minimise'} | {o.unit} | "
             f"{o.definition.replace('|', chr(92) + '|')} |"
             for o in REGISTRY]
    return "\n".join(rows)


if __name__ == "__main__":
    print(markdown_table())
