"""`uhex model`: the model in force (constants, where they came from, calibration record).

``--formulation NAME`` shows the model with that formulation applied (its windows and sweep
step in place of the file's; default ``paper``, the model file as it is) and the
formulation's own constants.
"""
from __future__ import annotations

from ..problem.formulation import PAPER
from .common import (add_formulation_option, add_model_option, formulation_from_args, formulation_line, model_from_args,
                     print_json)

#: Labels of the calibration record's keys where the key itself does not fit the column.
CALIBRATION_LABELS = {"min_transmission": "transmission"}


def add_parser(sub) -> None:
    p = sub.add_parser("model", help="show the model in force")
    add_model_option(p)
    add_formulation_option(p, default=PAPER)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)


def run(args) -> int:
    formulation = formulation_from_args(args)
    m = formulation.apply(model_from_args(args))
    d = m.as_dict()
    if args.json:
        print_json({**d, "formulation": formulation.as_dict()})
        return 0
    src = m.sources
    rows = [
        ("Lp", f"{m.Lp:g} mm"), ("Lm", f"{m.Lm:g} mm"),
        ("K", _pt(m.K)), ("O", _pt(m.O)), ("H", _pt(m.H)), ("AH", f"{m.AH:.6g} mm"),
        ("sigma", " ".join(f"{s:+d}" for s in m.sigma)),
        ("c1_limits", f"[{m.c1_limits[0]:.6g}, {m.c1_limits[1]:.6g}] mm"),
        ("c2_limits", f"[{m.c2_limits[0]:.6g}, {m.c2_limits[1]:.6g}] mm"),
        ("step_deg", f"{m.sweep_step_deg:g}°"), ("mode", m.sweep_mode),
        ("closed_pose", f"MCP {m.closed_pose_deg[0]:g}°, PIP {m.closed_pose_deg[1]:g}° (motion from 0° to it)"),
        ("torque_ratio", f"[{m.torque_ratio[0]:g}, {m.torque_ratio[1]:g}]"),
    ]
    if formulation.certified:
        rows += [("mu_min", f"{formulation.mu_min_deg:.6g}° (mu_{', mu_'.join(formulation.mu_angles)})"),
                 ("ratio_on", formulation.ratio_on)]
        src = {**src, "mu_min": f"formulation {formulation.name}", "ratio_on": f"formulation {formulation.name}"}
    print(f"model: {m.meta.get('name', '(unnamed)')}")
    print(formulation_line(formulation))
    for key, value in rows:
        print(f"  {key:<13}{value:<40}{src.get(key, '')}")
    calibration = m.meta.get("calibration")
    if isinstance(calibration, dict):
        print("calibration:")
        for key in ("opt1", "opt2", "score", "seed", "min_transmission"):
            if key in calibration:
                print(f"  {CALIBRATION_LABELS.get(key, key):<13}{calibration[key]}")
    caveats = m.meta.get("caveats")
    if caveats:
        print(f"caveats: {caveats}")
    return 0


def _pt(p) -> str:
    return f"({p[0]:.6g}, {p[1]:.6g}) mm"
