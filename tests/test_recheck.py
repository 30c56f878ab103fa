"""The re-check on finer sweeps and for clearance (uhex.recheck) agrees with direct evaluations."""
from __future__ import annotations

import numpy as np
import pytest

from certified_designs import ARTEFACT_1154, EARLIER_MODEL
from strategies import BOUNDS
from uhex import backend, evaluate
from uhex.model import VARIABLES, design_vector, load_model, published_designs
from uhex.model.sweep import sweep_poses
from uhex.recheck import RECHECK_STEPS_DEG, recheck

MODEL = load_model()
#: The 1,154 N·mm artefact of issue 9 (found on the earlier model).
ARTEFACT = design_vector(ARTEFACT_1154)


def designs():
    rng = np.random.default_rng(7)
    lo, hi = (np.array([BOUNDS[v][k] for v in VARIABLES]) for k in (0, 1))
    return np.vstack([ARTEFACT, published_designs(), lo + (hi - lo) * rng.random((60, 9))])


def test_the_default_steps_are_the_reports():
    assert RECHECK_STEPS_DEG == (5.0, 1.0)


@pytest.mark.parametrize("name", backend.available_backends())
def test_recheck_agrees_with_evaluating_a_model_of_that_sweep_step(name):
    X = designs()
    r = recheck(X, MODEL, steps_deg=(5, 1, 2.5), backend=name)
    assert [s.step_deg for s in r.sweeps] == [5.0, 1.0, 2.5]
    for s in r.sweeps:
        model = MODEL.replace(sweep_step_deg=s.step_deg)
        direct = evaluate(X, model, backend=name)
        poses = np.degrees(sweep_poses(model))
        assert np.array_equal(s.feasible, direct.feasible)
        for i in range(len(X)):
            checks = {"closed": direct.closed_ok[i], "sliders": direct.sliders_ok[i],
                      "torque_ratio": direct.ratio_ok[i]}
            assert s.failed[i] == [c for c, ok in checks.items() if not ok]
            k = direct.first_failure[i]
            if k < 0:
                assert s.first_failure[i] is None and s.first_failure_pose_deg[i] is None
            else:
                assert s.first_failure[i] in s.failed[i]
                assert s.first_failure_pose_deg[i] == tuple(poses[k])
    assert (~r.sweeps[1].feasible).any() and r.sweeps[1].feasible.any()
    pen = evaluate(X, MODEL, with_clearance=True).penetration
    np.testing.assert_array_equal(r.penetration, pen)
    assert np.array_equal(r.clear, pen == 0) and r.clear.any() and (~r.clear).any()


def test_the_1154_artefact_passes_at_10_degrees_and_fails_the_1_degree_recheck():
    ev = evaluate(ARTEFACT, EARLIER_MODEL)
    assert EARLIER_MODEL.sweep_step_deg == 10.0 and ev.feasible[0] and ev.magnitude[0] > 1000
    row = recheck(ARTEFACT, EARLIER_MODEL).row(0)
    assert [(c["step_deg"], c["feasible"]) for c in row["recheck"]] == [(5.0, True), (1.0, False)]
    assert row["recheck"][1]["first_failure"] in row["recheck"][1]["failed"]


def test_the_first_failing_constraint_is_the_one_failing_at_that_pose():
    """A design whose only failure is one slider window: that is what fails first."""
    x = published_designs()[1]   # the evolutionary design overruns a window on a 5° sweep
    s = recheck(x, MODEL, steps_deg=(5,)).sweeps[0]
    assert s.failed[0] == ["sliders"] and s.first_failure[0] == "sliders"
    narrow = MODEL.replace(torque_ratio=(0.999, 1.001))   # every pose breaks the ratio
    s = recheck(x, narrow, steps_deg=(5,)).sweeps[0]
    assert s.failed[0] == ["sliders", "torque_ratio"]   # sliders first in order, but not in the motion
    assert s.first_failure[0] == "torque_ratio" and s.first_failure_pose_deg[0] == (0.0, 0.0)


def test_clearance_as_a_constraint_is_named():
    model = MODEL.replace(clearance=MODEL.clearance.__class__(proximal_radius=40.0, as_constraint=True))
    r = recheck(published_designs(), model, steps_deg=(10,))
    assert (~r.clear).all()
    assert all("clearance" in f for f in r.sweeps[0].failed)
