"""`uhex evaluate`: feasibility, torques and objective of one design or a CSV of designs.

Each design is also re-checked as the report re-checks its best designs
(:func:`uhex.recheck.recheck`): on 5° and 1° sweeps (feasible on each, and the constraint
that fails first) and for clearance of the links from hand and finger (penetration in mm).

The verdict is the formulation's (``--formulation``, default ``certified``;
``docs/formulations.md``): ``feasible`` and ``violation`` are its own, ``checks`` and the
slider ranges are the sampled check's on the formulation's windows and sweep.  Under
``certified`` the result adds the certificate (certified or not, the failing constraint and
the cell or pose where it fails) and the minimum transmission angles: sampled over the
sweep for every design, and certified lower bounds over the continuous motion for
certified designs.
"""
from __future__ import annotations

import csv

import numpy as np

from ..errors import UhexError
from ..model import VARIABLES, design_dict, design_vector, sweep_poses
from ..model.design import DesignError
from ..problem.spaces import get_space
from ..recheck import recheck
from .common import add_fingers_option, add_formulation_option, add_model_option, formulation_from_args, \
    formulation_line, model_from_args, print_json, warn
from .design_args import parse_design_tokens


def add_parser(sub) -> None:
    p = sub.add_parser("evaluate", help="evaluate designs over the finger sweep")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--design", nargs="+", metavar="NAME=MM",
                     help="one design, e.g. BC=58 CD=10 DE=15 EF=51 FG=56 GH=100 (BK, CI, EJ default to 35, 16, 37)")
    src.add_argument("--designs", metavar="FILE.csv", help="CSV file: header = variable names, one design a row")
    add_model_option(p)
    add_formulation_option(p)
    add_fingers_option(p)
    p.add_argument("--json", action="store_true", help="JSON on stdout (an object, or a list for --designs)")
    p.set_defaults(run=run)


def read_designs_csv(path: str) -> np.ndarray:
    """(N, 9) designs from a CSV whose header names the variables (BK, CI, EJ may be left out)."""
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise UhexError(f"cannot read CSV {path!r}: {getattr(exc, 'strerror', None) or exc}") from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise UhexError(f"CSV {path!r} is empty (expected a header of variable names)")
    header = [h.strip() for h in rows[0]]
    for h in header:
        if h not in VARIABLES:
            raise UhexError(f"CSV {path!r}: unknown column {h!r} (expected variable names {', '.join(VARIABLES)})")
    if len(rows) == 1:
        raise UhexError(f"CSV {path!r} has a header but no designs")
    out = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise UhexError(f"CSV {path!r} line {line}: {len(row)} values for {len(header)} columns")
        try:
            out.append(design_vector({h: v.strip() for h, v in zip(header, row)}))
        except DesignError as exc:
            raise UhexError(f"CSV {path!r} line {line}: {exc}") from None
    return np.array(out)


def _warn_outside_bounds(designs: np.ndarray) -> None:
    space = get_space("experiment2")
    x = space.reduce(designs)
    for i, row in enumerate(x):
        out = [f"{v}={val:g} (bounds {lo:g}–{hi:g})" for v, val, lo, hi in zip(space.variables, row, space.lower, space.upper)
               if not lo <= val <= hi]
        if out:
            where = f"design {i + 1}: " if len(x) > 1 else ""
            warn(f"{where}outside the experiment bounds: {', '.join(out)}; evaluated anyway")


def run(args) -> int:
    formulation = formulation_from_args(args)
    model = formulation.apply(model_from_args(args))
    if args.design:
        designs = design_vector(parse_design_tokens(args.design))[None, :]
    else:
        designs = read_designs_csv(args.designs)
    _warn_outside_bounds(designs)
    verdict = formulation.evaluate(designs, model)
    nominal = formulation.certified or formulation.population is not None  # the detail is not the sampled check's
    ev = sampled_evaluation(designs, model) if nominal else verdict.detail
    again = recheck(designs, model)
    poses_deg = np.degrees(sweep_poses(model))
    mu = transmission_record(designs, model, verdict.feasible if formulation.certified else None)
    results = []
    for i in range(len(designs)):
        r = {"design": design_dict(designs[i]), "formulation": formulation.label(), **ev.row(i), **again.row(i)}
        f = r["first_failure_pose"]
        r["first_failure_pose_deg"] = None if f < 0 else [float(v) for v in poses_deg[f]]
        r["sampled_feasible"] = bool(ev.feasible[i])
        r["feasible"], r["violation"] = bool(verdict.feasible[i]), float(verdict.violation[i])
        if formulation.population is not None:
            _population_result(r, verdict, i, formulation)
        elif formulation.certified:
            r["certificate"] = verdict.detail.row(i)
        r["transmission"] = mu[i]
        results.append(r)
    if args.json:
        print_json(results[0] if args.design else results)
    else:
        print(formulation_line(formulation))
        for r in results:
            print()
            print(format_result(r))
            if "fingers" in r:
                print(format_fingers(r))
    return 0


def _population_result(r: dict, verdict, i: int, formulation) -> None:
    """Design ``i``'s object on a finger population: ``feasible``, ``violation`` and ``magnitude`` the
    population's; ``fingers`` each finger's; under certified the certificate of the first failing finger
    (or of the first finger).  The other figures stay the model file's own finger's (docs/fingers.md)."""
    detail = verdict.detail
    r["magnitude"] = None if not np.isfinite(verdict.magnitude[i]) else float(verdict.magnitude[i])
    r["population"] = {**formulation.population.record(), "feasible_fingers": int(detail.feasible[i].sum())}
    r["fingers"] = detail.fingers(i)
    if formulation.certified:
        bad = np.flatnonzero(~detail.feasible[i])
        j = int(bad[0]) if len(bad) else 0
        r["certificate"] = {**detail.certificates[j].row(i), "certified": bool(verdict.feasible[i]),
                            "finger": formulation.population.fingers[j].name}


def format_fingers(r: dict) -> str:
    """The per-finger table of a design on a population, and the population's line."""
    def num(x):
        return "n/a" if x is None else f"{x:.4f}"

    pop = r["population"]
    lines = ["", f"fingers ({pop['name']}, {len(r['fingers'])}; |tau| aggregate {pop['aggregate']})",
             f"  {'finger':<20}{'Lp':>6}{'Lm':>6}  {'feasible':<9}{'failing':<16}{'|tau|':>10}{'tau_MCP':>10}"
             f"{'tau_PIP':>10}"]
    for f in r["fingers"]:
        lines.append(f"  {f['name']:<20}{f['Lp']:>6.1f}{f['Lm']:>6.1f}  {'yes' if f['feasible'] else 'no':<9}"
                     f"{f['failing'] or '-':<16}{num(f['magnitude']):>10}{num(f['tau_mcp']):>10}"
                     f"{num(f['tau_pip']):>10}")
    verdict = "feasible for every finger" if r["feasible"] else \
        f"INFEASIBLE: feasible for {pop['feasible_fingers']} of {len(r['fingers'])} fingers"
    lines.append(f"population   {verdict}; |tau| ({pop['aggregate']}) {num(r['magnitude'])} N·mm")
    return "\n".join(lines)


def sampled_evaluation(designs, model):
    """The sampled check on ``model`` (the certified result keeps only its flags)."""
    from ..backend import evaluate

    return evaluate(designs, model)


def transmission_record(designs, model, certified=None) -> list[dict]:
    """Per design: each angle's sampled minimum over the sweep (degrees, and the pose), and for
    the designs flagged ``certified`` the certified lower bound over the continuous motion."""
    from ..certify import certified_min_transmission, min_transmission

    sampled = min_transmission(designs, model)
    out = [{x: {"sampled_min_deg": float(v[0][i]), "sampled_pose_deg": [float(a) for a in v[1][i]]}
            for x, v in sampled.items()} for i in range(len(designs))]
    rows = np.flatnonzero(certified) if certified is not None else np.array([], int)
    if len(rows):
        bounds = certified_min_transmission(designs[rows], model)
        for x, (lower, _, _) in bounds.items():
            for j, i in enumerate(rows):
                out[i][x]["certified_min_deg"] = float(lower[j])
    return out


def format_result(r: dict) -> str:
    """A readable block: the design, the verdict (or the failed check and where), the numbers."""
    d = r["design"]
    lines = ["design  " + "  ".join(f"{k}={v:g}" for k, v in d.items())]
    cert = r.get("certificate")
    if cert is not None:
        lines.append(_certificate_text(r, cert))
    elif "population" in r:
        ok = "feasible for every finger" if r["feasible"] else \
            f"INFEASIBLE for {len(r['fingers']) - r['population']['feasible_fingers']} of {len(r['fingers'])} fingers"
        lines.append(f"verdict {ok} ({r['formulation']}); violation {r['violation']:.4g}; the figures below are the "
                     "model file's finger's, the table after them each finger's")
    elif r["feasible"]:
        lines.append(f"verdict feasible ({r['formulation']})")
    else:
        failed = [k for k, ok in r["checks"].items() if not ok]
        where = r["first_failure_pose_deg"]
        at = f" (first at MCP {where[0]:g}°, PIP {where[1]:g}°)" if where else ""
        lines.append(f"verdict INFEASIBLE: {', '.join(failed)} check failed{at}; violation {r['violation']:.4g}")

    def num(x, unit=""):
        return "n/a" if x is None else f"{x:.4f}{unit}"

    lines.append(f"closed pose  tau_MCP {num(r['tau_mcp'], ' N·mm')}   tau_PIP {num(r['tau_pip'], ' N·mm')}   "
                 f"|tau| {num(r['magnitude'], ' N·mm')}  (per 1 N of actuator force)")
    c1, c2 = r["c1_range"], r["c2_range"]
    lines.append(f"sliders      c1 {num(c1[0])}–{num(c1[1])} mm   c2 {num(c2[0])}–{num(c2[1])} mm")
    lines.append(f"actuator     stroke {num(r['stroke'], ' mm')}")
    lines.append("transmission " + "   ".join(_mu_text(x, m) for x, m in r["transmission"].items()))
    lines.append("re-check     " + "   ".join(_recheck_text(c) for c in r["recheck"]))
    clear = r["clearance"]
    lines.append(f"clearance    {'clear' if clear['clear'] else 'NOT CLEAR'} of hand and finger "
                 f"(penetration {clear['penetration_mm']:.4f} mm over the sweep)")
    return "\n".join(lines)


def _certificate_text(r: dict, cert: dict) -> str:
    """'verdict certified (certified)' or 'verdict NOT CERTIFIED: transmission_G fails at MCP 80°, PIP 90° …'."""
    if cert["certified"]:
        return f"verdict certified ({r['formulation']}): every constraint holds at every pose of the motion"
    pose, cell = cert["pose_deg"], cert["cell_deg"]
    cell_text = "" if cell is None else f"MCP {cell[0]:.4g}–{cell[1]:.4g}°, PIP {cell[2]:.4g}–{cell[3]:.4g}°"
    how = "fails" if cert["proven"] else "cannot be proven"
    if cert["proven"] and pose is None and cell is not None:  # a sign reversal (docs/certified.md)
        how, where = "fails somewhere", f" in the cell {cell_text} (the torques reverse sign there, so they vanish)"
    else:
        where = "" if pose is None else f" at MCP {pose[0]:.4g}°, PIP {pose[1]:.4g}°"
        where += "" if cell is None else f" (cell {cell_text})"
    if "finger" in cert:
        how += f" on finger {cert['finger']}"
    sampled = "sampled-feasible" if cert["sampled_feasible"] else "sampled-infeasible"  # on its finger
    return (f"verdict NOT CERTIFIED ({r['formulation']}): {cert['failing']} {how}{where}; "
            f"violation {r['violation']:.4g}; {sampled}")


def _mu_text(name: str, m: dict) -> str:
    """'mu_G 1.28° (MCP 0°, PIP 0°; certified ≥ 1.279°)'."""
    p = m["sampled_pose_deg"]
    bound = f"; certified ≥ {m['certified_min_deg']:.4g}°" if "certified_min_deg" in m else ""
    return f"mu_{name} {m['sampled_min_deg']:.4g}° (MCP {p[0]:g}°, PIP {p[1]:g}°{bound})"


def _recheck_text(check: dict) -> str:
    """'5° sweep feasible' or '1° sweep INFEASIBLE: torque_ratio first (MCP 47°, PIP 0°)'."""
    head = f"{check['step_deg']:g}° sweep"
    if check["feasible"]:
        return f"{head} feasible"
    q = check["first_failure_pose_deg"]
    return f"{head} INFEASIBLE: {check['first_failure']} first (MCP {q[0]:g}°, PIP {q[1]:g}°)"
