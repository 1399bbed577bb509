"""The case keys of bed compaction (dem.compaction, dem.compaction_taps, dem.compaction_gamma):
their defaults, the dem.packing.Compaction they make, and one-line refusals of bad values
(exit 2 from ``graindamp check``, before any compute)."""

import sys
from pathlib import Path

import pytest

from coupling.case.errors import CaseError
from coupling.case.schema import MIN_COMPACTION_GAMMA
from coupling.stages.dem import compaction
from dem.packing import COMPACTION_FINAL_GAMMA, Compaction

sys.path.insert(0, str(Path(__file__).parent))
from test_case import resolve, state_e  # noqa: E402
from test_cli_check import QUICKSTART, assert_bad_case, graindamp  # noqa: E402


def test_no_compaction_by_default_and_taps_on_request():
    case = resolve(state_e())
    assert (case.dem.compaction, case.dem.compaction_taps, case.dem.compaction_gamma) == ("none", 30, 3.0)
    assert compaction(case) is None
    case = resolve(state_e(), ['dem.compaction="taps"', "dem.compaction_taps=12", "dem.compaction_gamma=2.5"])
    assert compaction(case) == Compaction(12, 2.5)


def test_the_first_tap_may_not_be_below_the_last():
    # the schema's copy of dem.packing's last-tap Γ (coupling.case may not import the bed code)
    assert MIN_COMPACTION_GAMMA == COMPACTION_FINAL_GAMMA


@pytest.mark.parametrize("override, key, allowed", [
    ('dem.compaction="tap"', "dem.compaction", '"none", "taps"'),
    ("dem.compaction_taps=0", "dem.compaction_taps", "[1, 10000]"),
    ("dem.compaction_taps=-5", "dem.compaction_taps", "[1, 10000]"),
    ("dem.compaction_taps=2.5", "dem.compaction_taps", "integer"),
    ("dem.compaction_gamma=0.2", "dem.compaction_gamma", "[0.4, 10]"),
    ("dem.compaction_gamma=-1", "dem.compaction_gamma", "[0.4, 10]"),
    ("dem.compaction_gamma=50", "dem.compaction_gamma", "[0.4, 10]"),
])
def test_bad_compaction_values_name_the_key_and_range(override, key, allowed):
    with pytest.raises(CaseError) as info:
        resolve(state_e(), [override])
    msg = str(info.value)
    assert info.value.key == key and key in msg and allowed in msg and "\n" not in msg, msg


def test_check_exits_2_on_a_zero_tap_count():
    proc = graindamp("check", QUICKSTART, "--set", 'dem.compaction="taps"', "--set", "dem.compaction_taps=0")
    assert_bad_case(proc, "dem.compaction_taps = 0", "[1, 10000]")
