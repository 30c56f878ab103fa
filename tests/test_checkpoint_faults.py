"""Damaged checkpoints are refused, never used (issue 14, items 1 and 5).

A partial checkpoint is edited the ways the issue found used as if true (or giving a
traceback), then resumed through the CLI: every one must end with exit status 2, one
line on stderr that says to delete the file, nothing on stdout, and the file untouched.
The same edits with the checksum recomputed (a consistent-looking file) must still be
refused by the field-by-field checks wherever a check can see them.
"""
from __future__ import annotations

import json
import math
import random

import pytest

from interrupt import StopAfter
from uhex.errors import UhexError
from uhex.model import load_model
from uhex.optimisers import checkpoint as ckmod
from uhex.optimisers.bruteforce import run_bruteforce
from uhex.problem.spaces import get_space

EXP1 = get_space("experiment1")


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def partial_checkpoint(model, tmp_path_factory):
    """The text of an interrupted step-8 checkpoint (some ranges done), and the uninterrupted result."""
    ck = tmp_path_factory.mktemp("ck") / "bf.json"
    with pytest.raises(KeyboardInterrupt):
        run_bruteforce(EXP1, model, step=8, chunk=128, checkpoint=ck, progress=StopAfter(35))
    doc = json.loads(ck.read_text())
    assert 0 < doc["evaluations"] < 5625 and doc["state"]["feasible"] > 1 and len(doc["state"]["top"]) > 1
    return ck.read_text(), run_bruteforce(EXP1, model, step=8)


def _cli(capsys, ck):
    from uhex.cli.bruteforce import main

    code = main(["--step", "8", "--checkpoint", str(ck), "--json", "--no-progress", "--formulation", "paper"])
    out, err = capsys.readouterr()
    return code, out, err


def _edit(doc, path, value):
    *head, last = path
    d = doc
    for k in head:
        d = d[k]
    d[last] = value(d[last]) if callable(value) else value


#: (name, path in the document, new value or function of the old one) — the issue's cases
EDITS = [
    ("state null", ("state",), None),
    ("state.feasible changed", ("state", "feasible"), lambda v: v + 1),
    ("a top-k magnitude changed", ("state", "top", 1, 1), lambda v: v * 1.001),
    ("a top-k index changed", ("state", "top", 0, 0), lambda v: v + 1),
    ("NaN top magnitude", ("state", "top", 0, 1), math.nan),
    ("state.top[0][1]='x'", ("state", "top", 0, 1), "x"),
    ('state.top="x"', ("state", "top"), "x"),
    ("state.top=[[1]]", ("state", "top"), [[1]]),
    ('state.least_violation="x"', ("state", "least_violation"), "x"),
    ('state.feasible="abc"', ("state", "feasible"), "abc"),
]


def _refused(capsys, ck, before: bytes):
    code, out, err = _cli(capsys, ck)
    assert code == 2 and out == "", (code, out, err)
    assert err.startswith("uhex: error: checkpoint") and err.count("\n") == 1, err
    assert "delete it to start over" in err and "Traceback" not in err
    assert ck.read_bytes() == before                       # never used, never rewritten
    return err


@pytest.mark.parametrize("name, path, value", EDITS, ids=[e[0] for e in EDITS])
def test_an_edited_checkpoint_is_refused(capsys, tmp_path, partial_checkpoint, name, path, value):
    text, _ = partial_checkpoint
    doc = json.loads(text)
    _edit(doc, path, value)
    ck = tmp_path / "bf.json"
    ck.write_text(json.dumps(doc, indent=1))
    err = _refused(capsys, ck, ck.read_bytes())
    assert "damaged" in err and "checksum" in err


@pytest.mark.parametrize("seed", range(12))
def test_one_random_digit_flipped_in_the_state_is_refused(capsys, tmp_path, partial_checkpoint, seed):
    text, _ = partial_checkpoint
    at = text.index('"state"')
    digits = [i for i in range(at, len(text)) if text[i].isdigit()]
    rng = random.Random(seed)
    while True:   # a flip in a float's 17th digit can leave its value, and so the content, unchanged
        i = rng.choice(digits)
        flipped = text[:i] + str((int(text[i]) + 1 + rng.randrange(9)) % 10) + text[i + 1:]
        if json.loads(flipped) != json.loads(text):
            break
    ck = tmp_path / "bf.json"
    ck.write_text(flipped)
    _refused(capsys, ck, ck.read_bytes())


@pytest.mark.parametrize("cut", [0.0, 0.3, 0.5, 0.99])
def test_a_truncated_checkpoint_is_refused(capsys, tmp_path, partial_checkpoint, cut):
    text, _ = partial_checkpoint
    ck = tmp_path / "bf.json"
    ck.write_text(text[: int(cut * len(text))])
    assert "not valid JSON" in _refused(capsys, ck, ck.read_bytes())


def test_a_file_that_is_not_json_is_refused(capsys, tmp_path):
    ck = tmp_path / "bf.json"
    ck.write_bytes(b"\x00\xff this is not JSON")
    assert "not valid JSON" in _refused(capsys, ck, ck.read_bytes())


def test_the_intact_checkpoint_resumes_to_the_uninterrupted_result(capsys, tmp_path, partial_checkpoint):
    text, reference = partial_checkpoint
    ck = tmp_path / "bf.json"
    ck.write_text(text)
    code, out, err = _cli(capsys, ck)
    assert code == 0, err
    d = json.loads(out)
    assert d["resumed"] and d["complete"] and d["evaluations"] == 5625
    assert d["magnitude"] == reference.magnitude and d["feasible_count"] == reference.feasible_count
    assert [(t["index"], t["magnitude"]) for t in d["top_k"]] == [(t.index, t.magnitude) for t in reference.top_k]


# --- the same edits in a re-sealed file: the field-by-field checks ------------------------------

def _top_swapped(top):
    return [top[1], top[0], *top[2:]]


#: (edit, words the refusal names); edits a consistent file could hold are not here (a changed
#: count or a slightly changed magnitude is only seen by the checksum)
RESEALED = [
    (("state",), None, "state is None"),
    (("state", "top", 0, 1), math.nan, "state.top[0] magnitude"),
    (("state", "top", 0, 1), "x", "state.top[0] magnitude"),
    (("state", "top"), "x", "state.top"),
    (("state", "top"), [[1]], "state.top[0]"),
    (("state", "top"), _top_swapped, "out of order"),
    (("state", "top", 0, 0), -1, "state.top[0] index"),
    (("state", "least_violation"), "x", "state.least_violation"),
    (("state", "least_violation"), [0, -1.0], "state.least_violation value"),
    (("state", "feasible"), "abc", "state.feasible"),
    (("state", "feasible"), -1, "state.feasible"),
    (("state", "feasible"), 10**9, "state.feasible"),
    (("state", "feasible"), True, "state.feasible"),
    (("state", "evaluations"), lambda v: v + 1, "state.evaluations"),
    (("evaluations",), lambda v: v - 1, "evaluations"),
    (("completed",), lambda v: [[v[0][0], v[0][1] + 1]], "evaluations"),
    (("completed",), [[0, 100], [50, 150]], "completed[1]"),
    (("completed",), [[0, 10**9]], "completed[0]"),
    (("completed",), "x", "completed"),
    (("complete",), True, "complete"),
    (("elapsed_s",), -1.0, "elapsed_s"),
    (("sessions",), "1", "sessions"),
]


@pytest.mark.parametrize("path, value, words", RESEALED, ids=[f"{'.'.join(map(str, p))}={v!r}"[:50]
                                                              for p, v, _ in RESEALED])
def test_a_resealed_impossible_checkpoint_is_refused_field_by_field(capsys, tmp_path, partial_checkpoint,
                                                                    path, value, words):
    text, _ = partial_checkpoint
    doc = json.loads(text)
    _edit(doc, path, value)
    doc["checksum"] = ckmod.checksum(doc)
    ck = tmp_path / "bf.json"
    ck.write_text(json.dumps(doc, indent=1))
    err = _refused(capsys, ck, ck.read_bytes())
    assert "damaged" in err and words in err and "checksum" not in err


def test_a_top_index_outside_the_completed_intervals_is_refused(model, tmp_path, partial_checkpoint):
    text, _ = partial_checkpoint
    doc = json.loads(text)
    doc["state"]["top"][-1][0] = doc["completed"][-1][1]      # the first index not yet evaluated
    doc["checksum"] = ckmod.checksum(doc)
    ck = tmp_path / "bf.json"
    ck.write_text(json.dumps(doc))
    with pytest.raises(UhexError, match="not a grid index of the completed intervals"):
        run_bruteforce(EXP1, model, step=8, checkpoint=ck)


# --- the code that evaluates is part of a run's identity (item 5) --------------------------------

@pytest.fixture
def small_checkpoint(model, tmp_path):
    ck = tmp_path / "bf.json"
    run_bruteforce(EXP1, model, step=8, checkpoint=ck, stop=300)
    return ck


def test_a_checkpoint_from_other_evaluation_source_is_refused(model, small_checkpoint, monkeypatch):
    monkeypatch.setattr(ckmod, "source_hash", lambda: "0" * 64)
    with pytest.raises(UhexError, match="other evaluation code.*delete it to start over"):
        run_bruteforce(EXP1, model, step=8, checkpoint=small_checkpoint, stop=300)


def test_a_checkpoint_from_another_uhex_version_is_refused(model, small_checkpoint, monkeypatch):
    from importlib import metadata

    real = metadata.version
    monkeypatch.setattr(metadata, "version", lambda dist: "999.0" if dist == "uhex" else real(dist))
    with pytest.raises(UhexError, match="other evaluation code"):
        run_bruteforce(EXP1, model, step=8, checkpoint=small_checkpoint, stop=300)


def test_the_same_code_resumes(model, small_checkpoint):
    assert run_bruteforce(EXP1, model, step=8, checkpoint=small_checkpoint, stop=300).session_evaluations == 0


def test_the_source_hash_covers_the_evaluation_code():
    from pathlib import Path

    import uhex

    root = Path(uhex.__file__).parent
    for rel in ckmod.CODE_FILES:
        p = root / rel
        assert p.is_file() or (p.is_dir() and any(p.rglob("*.py"))), rel
    assert {"model", "kernel", "backend.py"} <= set(ckmod.CODE_FILES)
    doc = json.loads(json.dumps(ckmod.code_identity("numba")))
    assert doc["source"] == ckmod.source_hash() and len(doc["source"]) == 64 and doc["numpy"]


def test_an_old_format_checkpoint_is_refused_with_what_to_do(model, small_checkpoint):
    doc = json.loads(small_checkpoint.read_text())
    doc["version"] = 1
    small_checkpoint.write_text(json.dumps(doc))
    with pytest.raises(UhexError, match="format version 1.*delete it to start over"):
        run_bruteforce(EXP1, model, step=8, checkpoint=small_checkpoint, stop=300)
