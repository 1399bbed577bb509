"""Which finished runs the benches and sweeps may reuse (coupling.pipeline.recorded_case_matches)."""

import json
from pathlib import Path

from coupling.case import load_case
from coupling.pipeline import recorded_case_matches

QUICKSTART = Path(__file__).resolve().parents[2] / "cases" / "quickstart.toml"


def recorded(case):
    return json.loads(json.dumps(case.to_dict(), default=str))


def test_same_case_read_from_another_checkout_matches():
    case = load_case(QUICKSTART)
    stored = recorded(case)
    stored["source"] = "/elsewhere/cases/quickstart.toml"
    assert recorded_case_matches(stored, case)


def test_changed_value_does_not_match():
    case = load_case(QUICKSTART)
    other = load_case(QUICKSTART, ["drive.frequency=120"])
    assert not recorded_case_matches(recorded(other), case)


def test_key_the_case_gained_since_does_not_make_it_stale():
    case = load_case(QUICKSTART)
    stored = recorded(case)
    del stored["drive"]["frequency"]  # an older manifest that never recorded this key
    assert recorded_case_matches(stored, case)
    assert not recorded_case_matches(None, case)


def test_checkpoint_resumes_from_a_copy_of_the_case_file(tmp_path):
    """Checkpoints use the same identity: a copy of the case file elsewhere resumes the run,
    another drive does not."""
    from coupling.stages.dem import load_checkpoint, write_checkpoint
    copy = tmp_path / "elsewhere" / "quickstart.toml"
    copy.parent.mkdir()
    copy.write_text(QUICKSTART.read_text())
    ckpt = tmp_path / "checkpoint.pkl"
    write_checkpoint(ckpt, load_case(QUICKSTART), {"marker": 1})
    assert load_checkpoint(ckpt, load_case(copy))["marker"] == 1
    assert load_checkpoint(ckpt, load_case(copy, ["drive.frequency=120"])) is None
