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
