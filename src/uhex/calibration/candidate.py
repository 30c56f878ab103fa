"""The certified formulation re-derived for a calibrated model other than the shipped one.

    python -m uhex.calibration.candidate MODEL OUT

writes a formulations file (docs/formulations.md) for ``--model MODEL --formulation OUT:NAME``:

* ``[certified]``: the shipped certified formulation's rules (angles, the strict torque ratio)
  with the slider windows and μ_min re-derived for MODEL
  (:func:`uhex.problem.formulation.derive_certified`: the tightest windows over both published
  designs' continuous motion, μ_min 0.1° below what they keep).  The strict ratio certifies the
  published designs only when neither passes through an actuator dead point (μ_A = 0) on MODEL;
* ``[certified_direction]``: the same, the ratio judged on the torque vector's direction, which
  leaves an actuator dead point to the transmission angle μ_A.

Used for models other than the shipped one: a candidate of ``uhex calibrate`` with other
settings, or the earlier calibration without a transmission requirement
(``src/uhex/model/data/earlier/``, docs/calibration.md).
"""
from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

from ..certify.transmission import certified_min_transmission
from ..errors import UhexError
from ..model import load_model, published_designs
from ..problem.formulation import CERTIFIED, Formulation, derive_certified, shipped_formulations


def _array(values) -> str:
    return "[" + ", ".join(repr(float(x)) for x in values) + "]"


def _table(name: str, model, file: str, f: Formulation, why: str) -> str:
    d = derive_certified(model, base=f)
    need = model.meta.get("calibration", {}).get("min_transmission_deg", 0.0)
    return f'''
[{name}]
description = "{f.description} (re-derived for {file}; ratio on the {f.ratio_on})"
check = "certified"
c1_limits = {_array(d["c1_limits"])}
c2_limits = {_array(d["c2_limits"])}
mu_min_deg = {float(d["mu_min_deg"])!r}
mu_angles = [{", ".join('"' + a + '"' for a in f.mu_angles)}]
ratio_on = "{f.ratio_on}"

[{name}.source]
derived_for = "{file}"
windows = "uhex.certify.windows.continuous_windows({file}, this table's options): c1 in {_array(d["c1_range"])}, c2 in {_array(d["c2_range"])} mm over the continuous motion of both published designs, widened by the margin {d["margin_mm"]:g} mm; both published designs certified: {str(d["certified"]).lower()}"
mu_min_deg = "uhex.certify.windows.transmission_threshold({file}): both published designs keep mu_B, mu_J, mu_G >= {d["mu_largest_deg"]!r} deg (certified lower bound; mu_{d["mu_angle"]}), less the margin 0.1 deg; stage 1 of its calibration required >= {need:g} deg"
ratio_on = "{why}"
'''


def candidate_formulations(model_path: str) -> str:
    """The formulations file's text for the model file ``model_path`` (see the module text)."""
    model = load_model(model_path)
    file = Path(model_path).name
    base = shipped_formulations()[CERTIFIED]
    mu_a = certified_min_transmission(published_designs(), model, angles=("A",))["A"][0]
    mu_a_text = ", ".join(f"{max(0.0, float(v)):.2f}" for v in mu_a)
    return (f"# The certified formulation re-derived for the model {file}\n"
            f"# (python -m uhex.calibration.candidate; docs/calibration.md), for --model {file} "
            "--formulation THIS_FILE:NAME.\n"
            + _table("certified", model, file, base,
                     f"torque: the shipped certified formulation's rule (the strict ratio); the published designs "
                     f"keep mu_A >= {mu_a_text} deg on this model (certified lower bounds, brute force, "
                     "evolutionary; 0 is an actuator dead point, where this table cannot certify them)")
            + _table("certified_direction", model, file, replace(base, ratio_on="direction"),
                     "direction: the ratio on the torque direction, which leaves an actuator dead point to "
                     "mu_A (docs/certified.md)"))


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print("usage: python -m uhex.calibration.candidate MODEL OUT", file=sys.stderr)
        return 2
    try:
        text = candidate_formulations(argv[0])
        Path(argv[1]).write_text(text, encoding="utf-8")
    except UhexError as exc:
        print(f"uhex: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"uhex: error: cannot write {argv[1]!r}: {exc.strerror}", file=sys.stderr)
        return 2
    print(f"wrote {argv[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
