"""dem.threads: a count or "auto" (coupling.stages.dem.run_threads), the same run whatever it is.

"auto" is GRAINDAMP_THREADS where it is set, else the cores this process may use; a sweep's
worker takes one thread (its points share the cores); the count is no part of a case's identity,
since any count gives the same bits (tests/dem/test_step_paths.py compares them)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from coupling import cli, sweep as sweep_mod
from coupling.case import CaseError, load_case
from coupling.pipeline import recorded_case_matches
from coupling.stages.dem import run_threads

REPO = Path(__file__).resolve().parents[2]
STATE_E = REPO / "cases" / "state_e_gas_like.toml"


def test_auto_is_the_cores_this_process_may_use(monkeypatch):
    monkeypatch.delenv("GRAINDAMP_THREADS", raising=False)
    assert load_case(STATE_E).dem.threads == "auto"
    assert run_threads("auto") == len(os.sched_getaffinity(0))
    assert run_threads(3) == 3
    monkeypatch.setenv("GRAINDAMP_THREADS", "5")
    assert run_threads("auto") == 5 and run_threads(2) == 2  # a count in the case wins


@pytest.mark.parametrize("value", ["0", "65", "two", "1.5"])
def test_a_bad_thread_count_in_the_environment_names_it(monkeypatch, value):
    monkeypatch.setenv("GRAINDAMP_THREADS", value)
    with pytest.raises(CaseError, match=r"GRAINDAMP_THREADS.*\[1, 64\]"):
        run_threads("auto")


def test_check_prints_what_auto_gives_and_a_bad_value_exits_2(monkeypatch, capsys):
    monkeypatch.setenv("GRAINDAMP_THREADS", "2")
    assert cli.main(["check", str(STATE_E)]) == 0
    assert "threads auto (2 on this machine)" in capsys.readouterr().out
    assert cli.main(["check", str(STATE_E), "--set", 'dem.threads="many"']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "dem.threads" in err[0] and '"auto"' in err[0]
    monkeypatch.setenv("GRAINDAMP_THREADS", "0")
    assert cli.main(["check", str(STATE_E)]) == 2
    assert "GRAINDAMP_THREADS" in capsys.readouterr().err


def test_the_thread_count_is_no_part_of_a_cases_identity():
    one = load_case(STATE_E, ["dem.threads=1"])
    recorded = one.to_dict()
    for threads in ("auto", 4):
        assert recorded_case_matches(recorded, load_case(STATE_E, [f"dem.threads={threads!r}".replace("'", '"')]))
    assert not recorded_case_matches(recorded, load_case(STATE_E, ["dem.skin=0.2"]))


def test_a_sweep_point_runs_on_one_thread(monkeypatch, tmp_path):
    seen = {}

    def fake_run_case(case, out, **kw):
        seen["threads"] = case.dem.threads
        raise RuntimeError("stop here")

    import coupling.pipeline as pipeline
    monkeypatch.setattr(pipeline, "run_case", fake_run_case)
    for given, runs_on in (("auto", 1), (3, 3)):
        case = load_case(STATE_E, [f"dem.threads={given!r}".replace("'", '"')])
        rec = sweep_mod.run_point(case, str(tmp_path))
        assert rec["status"] == "failed" and "stop here" in rec["message"]
        assert seen["threads"] == runs_on
