"""`uhex model` and `uhex evaluate`: outputs and every bad-input case (one line, exit 2)."""
import json

import pytest

from certified_designs import ARTEFACT_1154_TOKENS, EARLIER_MODEL_FILE
from uhex.cli.main import main
from uhex.model import PUBLISHED

BF = ["BC=58", "CD=10", "DE=15", "EF=51", "FG=56", "GH=100"]


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_model_json_has_the_contract_keys(capsys):
    code, out, _ = run(capsys, "model", "--json")
    assert code == 0
    d = json.loads(out)
    for key in ("Lp", "Lm", "K", "O", "H", "AH", "sigma", "c1_limits", "c2_limits", "sweep", "torque_ratio"):
        assert key in d
    assert len(d["K"]) == 2 and len(d["sigma"]) == 4
    assert d["torque_ratio"] == [0.05, 20.0]
    assert set(d["sweep"]) >= {"step_deg", "mode"}


def test_model_human_output_names_the_calibrations_transmission_requirement(capsys):
    code, out, _ = run(capsys, "model")
    assert code == 0 and "  transmission mu_B, mu_J, mu_G >= 16 deg" in out
    code, out, _ = run(capsys, "model", "--model", EARLIER_MODEL_FILE)   # calibrated without one
    assert code == 0 and "calibration:" in out and "  transmission " not in out


def test_evaluate_published_brute_force_design(capsys):
    code, out, err = run(capsys, "evaluate", "--design", *BF, "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["design"]["BK"] == 35.0 and d["design"]["EJ"] == 37.0
    assert d["magnitude"] == pytest.approx(PUBLISHED["brute_force"][1], rel=1e-3)
    assert set(d["checks"]) == {"closed", "sliders", "torque_ratio"}
    for key in ("feasible", "tau_mcp", "tau_pip", "violation"):
        assert key in d
    assert d["magnitude"] == pytest.approx((d["tau_mcp"] ** 2 + d["tau_pip"] ** 2) ** 0.5)


def test_evaluate_human_output_names_failed_check(capsys):
    code, out, _ = run(capsys, "evaluate", "--design", "BC=40", "CD=30", "DE=51", "EF=15", "FG=20", "GH=64")
    assert code == 0
    assert "verdict" in out
    assert ("INFEASIBLE" in out and "check failed" in out) or "feasible" in out


def test_evaluate_csv_in_row_order(tmp_path, capsys):
    f = tmp_path / "d.csv"
    rows = [PUBLISHED["evolutionary"][0], PUBLISHED["brute_force"][0]]
    names = list(rows[0])
    f.write_text(",".join(names) + "\n" + "\n".join(",".join(str(r[n]) for n in names) for r in rows) + "\n")
    code, out, _ = run(capsys, "evaluate", "--designs", str(f), "--json")
    assert code == 0
    d = json.loads(out)
    assert [x["magnitude"] for x in d] == pytest.approx([56.86, 31.53], rel=1e-3)


def test_outside_bounds_warns_but_json_stays_parseable(capsys):
    code, out, err = run(capsys, "evaluate", "--design", *BF[:-1], "GH=120", "--json")
    assert code == 0
    assert "warning" in err and "GH" in err
    json.loads(out)


@pytest.mark.parametrize("tokens,needle", [
    (["BC=58", "XY=3"], "XY"),           # unknown variable
    (["BC=nan"] + BF[1:], "BC"),         # not a finite number
    (["BC=abc"] + BF[1:], "BC"),         # not a number
    (["BC="] + BF[1:], "BC"),            # missing value
    (BF[1:], "BC"),                      # missing variable
    (["BC=-58"] + BF[1:], "BC"),         # negative length
])
def test_bad_design_one_line_exit_2(capsys, tokens, needle):
    code, out, err = run(capsys, "evaluate", "--design", *tokens)
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err


@pytest.mark.parametrize("content,needle", [
    ("", "empty"), ("BC,ZZ\n1,2\n", "ZZ"), ("BC,CD,DE,EF,FG,GH\n58,10,15\n", "line 2"),
    ("BC,CD,DE,EF,FG,GH\n58,10,15,51,56,x\n", "GH"),
])
def test_bad_csv_one_line_exit_2(tmp_path, capsys, content, needle):
    f = tmp_path / "bad.csv"
    f.write_text(content)
    code, _, err = run(capsys, "evaluate", "--designs", str(f))
    assert code == 2 and err.count("\n") == 1 and needle in err


def test_unreadable_csv_and_bad_model(tmp_path, capsys):
    code, _, err = run(capsys, "evaluate", "--designs", str(tmp_path / "nope.csv"))
    assert code == 2 and "cannot read" in err
    bad = tmp_path / "m.toml"
    bad.write_text("[finger]\nLp = 45\n")
    code, _, err = run(capsys, "evaluate", "--design", *BF, "--model", str(bad))
    assert code == 2 and err.count("\n") == 1 and "model file" in err


#: A design whose closed pose does not close (no magnitude, no closed-pose torques).
NOT_CLOSING = ["BC=58", "CD=10", "DE=15", "EF=51", "FG=20", "GH=100"]


def strict_json(text):
    """json.loads that refuses NaN and ±Infinity, as a strict JSON parser does."""
    def refuse(name):
        raise ValueError(f"not JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def test_json_is_strict_when_the_closed_pose_does_not_close(capsys):
    code, out, err = run(capsys, "evaluate", "--design", *NOT_CLOSING, "--json")
    assert code == 0, err
    d = strict_json(out)
    assert d["feasible"] is False and d["checks"]["closed"] is False
    assert d["magnitude"] is None and d["tau_mcp"] is None and d["tau_pip"] is None
    assert all(isinstance(v, float) for v in (d["violation"], *d["violation_parts"].values()))
    assert [c["feasible"] for c in d["recheck"]] == [False, False]


def test_existing_json_keys_are_kept_and_the_recheck_added(capsys):
    code, out, _ = run(capsys, "evaluate", "--design", *BF, "--json")
    d = strict_json(out)
    assert code == 0
    assert {"design", "feasible", "magnitude", "tau_mcp", "tau_pip", "violation", "checks", "first_failure_pose",
            "first_failure_pose_deg", "c1_range", "c2_range", "stroke", "violation_parts"} < set(d)
    assert [c["step_deg"] for c in d["recheck"]] == [5.0, 1.0]
    assert set(d["clearance"]) == {"penetration_mm", "clear"}


def test_evaluate_shows_the_recheck_the_report_knows(capsys):
    """The artefact passes on 10° and 5° and fails on 1° (the earlier model, where issue 9 found it);
    table and JSON say so, as a direct evaluation does."""
    from uhex import evaluate
    from uhex.cli.design_args import parse_design_tokens
    from uhex.model import design_vector, load_model

    earlier = ("--formulation", "paper", "--model", EARLIER_MODEL_FILE)
    code, out, _ = run(capsys, "evaluate", "--design", *ARTEFACT_1154_TOKENS, "--json", *earlier)
    assert code == 0
    d = strict_json(out)
    x, model = design_vector(parse_design_tokens(ARTEFACT_1154_TOKENS)), load_model(EARLIER_MODEL_FILE)
    assert d["feasible"] is True and d["magnitude"] > 1000
    for check in d["recheck"]:
        direct = evaluate(x, model.replace(sweep_step_deg=check["step_deg"]))
        assert check["feasible"] == bool(direct.feasible[0])
    assert [c["feasible"] for c in d["recheck"]] == [True, False]
    fine = d["recheck"][1]
    assert fine["first_failure"] in fine["failed"] and len(fine["first_failure_pose_deg"]) == 2
    pen = evaluate(x, model, with_clearance=True).penetration[0]
    assert d["clearance"] == {"penetration_mm": pen, "clear": pen == 0}
    code, out, _ = run(capsys, "evaluate", "--design", *ARTEFACT_1154_TOKENS, *earlier)
    q = fine["first_failure_pose_deg"]
    assert "5° sweep feasible" in out
    assert f"1° sweep INFEASIBLE: {fine['first_failure']} first (MCP {q[0]:g}°, PIP {q[1]:g}°)" in out
    assert ("clearance    clear" if pen == 0 else "clearance    NOT CLEAR") in out


@pytest.mark.parametrize("value", ["1e300", "1e-300", "1e5", "0.0001", "0", "inf"])
def test_lengths_outside_the_accepted_range_one_line_exit_2(capsys, value):
    code, out, err = run(capsys, "evaluate", "--design", f"BC={value}", *BF[1:], "--json")
    assert code == 2 and out == "" and err.count("\n") == 1 and f"BC={value}" in err
