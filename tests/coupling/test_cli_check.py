"""`graindamp check` / `run` exit statuses (CASES.md): 0 ok, 2 bad case (one line naming the key,
never a traceback), 3 instability. Subprocess tests use `python -m coupling.cli`."""

from __future__ import annotations

import subprocess
import sys
import types
from pathlib import Path

import pytest

from coupling import cli

REPO = Path(__file__).resolve().parents[2]
STATE_E = REPO / "cases" / "state_e_gas_like.toml"
QUICKSTART = REPO / "cases" / "quickstart.toml"


def graindamp(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "coupling.cli", *map(str, args)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )


def assert_bad_case(proc: subprocess.CompletedProcess, *needles: str) -> None:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout
    assert proc.stderr.startswith("error: ")
    assert len(proc.stderr.strip().splitlines()) == 1
    for needle in needles:
        assert needle in proc.stderr


def test_check_prints_resolved_case():
    proc = graindamp("check", STATE_E)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "17048" in out  # N from 557 g
    for needle in ("Γ = 6", "A = ", "dt = ", "t_R = ", "DEM steps", "particle-steps/s", "warnings"):
        assert needle in out


def test_check_with_fidelity_and_set():
    proc = graindamp("check", QUICKSTART, "--fidelity", "reference", "--set", "drive.frequency=50")
    assert proc.returncode == 0, proc.stderr
    assert "fidelity reference" in proc.stdout and "f = 50 Hz" in proc.stdout


def test_check_bad_value_exits_2(tmp_path):
    proc = graindamp("check", STATE_E, "--set", "drive.gamma=-1")
    assert_bad_case(proc, "drive.gamma", "-1", "> 0")


def test_check_unknown_key_exits_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(STATE_E.read_text().replace("[drive]\n", "[drive]\ngama = 6.0\n"))
    assert_bad_case(graindamp("check", bad), "drive.gama", "allowed keys")


def test_check_bad_toml_exits_2(tmp_path):
    bad = tmp_path / "syntax.toml"
    bad.write_text("[drive\nfrequency = 100\n")
    assert_bad_case(graindamp("check", bad), "syntax.toml", "invalid TOML")


def test_check_missing_file_exits_2(tmp_path):
    assert_bad_case(graindamp("check", tmp_path / "absent.toml"), "absent.toml")


def test_check_malformed_set_exits_2():
    assert_bad_case(graindamp("check", STATE_E, "--set", "drive.gamma"), "--set", "drive.gamma")


def test_check_overfull_exits_2():
    assert_bad_case(graindamp("check", STATE_E, "--set", "particles.total_mass=2.0"),
                    "particles.total_mass", "random close packing")


# -- run, in-process with stand-ins for the pipeline and the DEM's InstabilityError --------


@pytest.fixture
def fake_pipeline(monkeypatch):
    calls = []

    class InstabilityError(RuntimeError):
        pass

    pipeline = types.ModuleType("coupling.pipeline")

    def run_case(case, out_dir):
        calls.append((case, out_dir))
        if case.drive.gamma > 100:
            raise InstabilityError("kinetic energy blew up at t = 0.01 s")
        return Path(out_dir) / case.name

    pipeline.run_case = run_case
    dem_errors = types.ModuleType("dem.errors")
    dem_errors.InstabilityError = InstabilityError
    monkeypatch.setitem(sys.modules, "coupling.pipeline", pipeline)
    monkeypatch.setitem(sys.modules, "dem.errors", dem_errors)
    return calls


def test_run_calls_pipeline(fake_pipeline, tmp_path, capsys):
    rc = cli.main(["run", str(QUICKSTART), "--out", str(tmp_path), "--fidelity", "standard"])
    assert rc == 0
    (case, out_dir), = fake_pipeline
    assert case.name == "quickstart" and case.fidelity == "standard"
    assert Path(out_dir) == tmp_path
    assert str(tmp_path / "quickstart") in capsys.readouterr().out


def test_run_default_out_dir(fake_pipeline):
    assert cli.main(["run", str(QUICKSTART)]) == 0
    assert Path(fake_pipeline[0][1]) == Path("out")


def test_run_instability_exits_3(fake_pipeline, capsys):
    rc = cli.main(["run", str(QUICKSTART), "--set", "drive.gamma=500"])
    assert rc == 3
    err = capsys.readouterr().err.splitlines()  # the case's warnings may come first
    assert any(line.startswith("unstable: kinetic energy blew up") for line in err)


def test_run_bad_case_exits_2_before_pipeline(fake_pipeline, capsys):
    rc = cli.main(["run", str(QUICKSTART), "--set", "drive.frequency=0"])
    assert rc == 2 and fake_pipeline == []
    assert "drive.frequency" in capsys.readouterr().err
