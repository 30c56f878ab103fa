"""The finger-population study section, on a tiny budget (the full one: FingerConfig())."""
import numpy as np

from uhex import jsonio
from uhex.model import design_vector, load_model
from uhex.model.fingers import load_population
from uhex.problem.formulation import load_formulation
from uhex.study.fingers import FingerConfig, finger_study

from fingers_data import EXTREMES


def test_tiny_finger_study(tmp_path):
    path = tmp_path / "extremes.toml"
    path.write_text(EXTREMES)
    config = FingerConfig(runs=1, pop_size=60, n_gen=15, algorithms=("ga",))
    s = finger_study(tmp_path / "fig", config, population=path)
    assert [r["algorithm"] for r in s.robust_runs] == ["ga"] and len(s.single_runs) == 1
    assert s.robust is not None and s.robust.feasible and s.robust.failed_fingers == []
    # the per-finger numbers are each finger's certified verdict, recomputed here independently
    model, pop, form = load_model(), load_population(path), load_formulation("certified")
    for d in (s.robust, s.single):
        x = design_vector(d.design)[None, :]
        for j, row in enumerate(d.fingers):
            alone = form.evaluate(x, pop.model_for(model, j))
            assert row["feasible"] == bool(alone.feasible[0])
            assert row["magnitude"] == float(alone.magnitude[0])
        assert d.worst_magnitude == min(r["magnitude"] for r in d.fingers)
        assert d.failed_fingers == [r["name"] for r in d.fingers if not r["feasible"]]
    assert s.gain_worst == s.robust.worst_magnitude - s.single.worst_magnitude
    assert set(s.figures) == {"fingers_magnitude", "fingers_smallest", "fingers_largest"}
    assert all(p.stat().st_size > 10_000 for p in s.figures.values())
    assert s.population["sha256"] == pop.digest()
    text = jsonio.dumps(s.to_dict())
    assert "NaN" not in text and np.isfinite(s.robust.magnitude)


def test_a_given_single_design_skips_its_runs(tmp_path):
    path = tmp_path / "extremes.toml"
    path.write_text(EXTREMES)
    given = [58, 10, 15, 51, 56, 100, 35, 16, 37]
    s = finger_study(tmp_path, FingerConfig(runs=1, pop_size=6, n_gen=1, algorithms=("ga",)), population=path,
                     single_design=given)
    assert s.single_runs == [] and s.single.design == dict(zip(s.single.design, map(float, given)))
    assert s.single.failed_fingers == ["small"]   # the published design's sliders leave the small finger's window
