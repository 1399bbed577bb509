"""`graindamp check` / `run` exit statuses (CASES.md): 0 ok, 2 bad case (one line naming the key,
never a traceback), 3 instability. Subprocess tests use `python -m coupling.cli`."""

from __future__ import annotations

import os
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
    assert_bad_case(proc, "drive.gamma", "-1", "(0, 100]")


def test_check_unknown_key_exits_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(STATE_E.read_text().replace("[drive]\n", "[drive]\ngama = 6.0\n"))
    assert_bad_case(graindamp("check", bad), "drive.gama", "allowed keys")


def test_check_reports_every_error_of_the_key_table_at_once(tmp_path):
    """A minimal case with three independent mistakes: one run of check names all three,
    one line each, in file order, and exits 2."""
    bad = tmp_path / "bad.toml"
    bad.write_text('[case]\nname = "x"\n\n[particles]\ndiameter = 2e-3\ncount = 10\n\n'
                   '[container]\nmaterial = "pmma"\ninner_diameter = 0.02\ninner_height = 0.02\nlids = true\n\n'
                   '[drive]\nfrequency = 100\ngamma = -1\ntransient_periods = 2\nanalysis_periods = 2\n')
    proc = graindamp("check", bad)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 3 and all(line.startswith("error: ") for line in lines), proc.stderr
    assert "particles.material" in lines[0] and "required" in lines[0]
    assert "container.lids" in lines[1] and "unknown key" in lines[1]
    assert "drive.gamma" in lines[2] and "-1" in lines[2]
    # fixed, the case checks
    good = bad.read_text().replace("diameter = 2e-3\n", 'material = "steel_304"\ndiameter = 2e-3\n', 1)
    bad.write_text(good.replace("lids = true", "lid = true").replace("gamma = -1", "gamma = 2"))
    assert graindamp("check", bad).returncode == 0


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


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_check_packing_fifo_exits_2_at_once(tmp_path):
    # the open() of a FIFO blocks until a writer comes: check hung here
    os.mkfifo(tmp_path / "bed.csv")
    case = tmp_path / "fifo.toml"
    case.write_text('[case]\nname = "fifo"\n[particles]\nmaterial = "steel_304"\npacking = "bed.csv"\n'
                    '[container]\nmaterial = "pmma"\ninner_diameter = 0.014\ninner_height = 0.012\n'
                    '[drive]\nfrequency = 100.0\ngamma = 3.0\ntransient_periods = 1\nanalysis_periods = 1\n')
    assert_bad_case(graindamp("check", case), 'particles.packing = "bed.csv"', "FIFO")


# -- run, in-process with stand-ins for the pipeline and the DEM's InstabilityError --------


@pytest.fixture
def fake_pipeline(monkeypatch):
    calls = []

    class InstabilityError(RuntimeError):
        pass

    pipeline = types.ModuleType("coupling.pipeline")

    def run_case(case, out_dir, **options):  # progress=, checkpoint options
        calls.append((case, out_dir))
        if case.drive.gamma > 50:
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
    rc = cli.main(["run", str(QUICKSTART), "--set", "drive.gamma=60"])
    assert rc == 3
    err = capsys.readouterr().err.splitlines()  # the case's warnings may come first
    assert any(line.startswith("unstable: kinetic energy blew up") for line in err)


def test_run_bad_case_exits_2_before_pipeline(fake_pipeline, capsys):
    rc = cli.main(["run", str(QUICKSTART), "--set", "drive.frequency=0"])
    assert rc == 2 and fake_pipeline == []
    assert "drive.frequency" in capsys.readouterr().err


# -- check on a sweep file: every point resolved, the total cost, before hours of compute ----

FIG6 = REPO / "cases" / "fig6_sweep.toml"


def test_check_sweep_lists_every_point_and_sums_their_cost(capsys):
    from coupling.case import load_case

    assert cli.main(["check", str(FIG6)]) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if line.strip().endswith(("min", "h", "days", " s"))
            and line.split()[0].replace(".", "").isdigit()]
    assert len(rows) == 28
    assert {(float(r[0]), float(r[1])) for r in rows} == {
        (f, g) for f in (20, 50, 100, 150, 200, 250, 300) for g in (0.8, 1.2, 2.5, 6)}
    # the same points built the way `graindamp run --set` builds them, not through the sweep loader
    expected = sum(load_case(STATE_E, [f"drive.frequency={f}", f"drive.gamma={g}"]).cost_estimate()["particle_steps"]
                   for f in (20, 50, 100, 150, 200, 250, 300) for g in (0.8, 1.2, 2.5, 6))
    total_line = next(line for line in out.splitlines() if line.startswith("total"))
    assert float(total_line.split()[1]) == pytest.approx(expected, rel=5e-4)
    assert "28 points" in out and "warnings" in out


def test_check_sweep_counts_each_warning_once(tmp_path, capsys):
    sweep = tmp_path / "s.toml"
    sweep.write_text(f'base = "{STATE_E.as_posix()}"\n[set]\n"case.fidelity" = "fast"\n'
                     '[axes]\n"drive.frequency" = [100, 250]\n')
    assert cli.main(["check", str(sweep)]) == 0
    out = capsys.readouterr().out
    assert "(2 of 2 points)" in out          # the fast preset's sound warning, on both points
    assert "f = 250 Hz" in out and "(1 of 2 points)" in out  # the softening warning, on one


def test_check_sweep_bad_point_exits_2(tmp_path):
    sweep = tmp_path / "bad_sweep.toml"
    sweep.write_text(f'base = "{STATE_E.as_posix()}"\n[axes]\n"drive.gamma" = [6, -1]\n')
    assert_bad_case(graindamp("check", sweep), "drive.gamma", "-1", "sweep point")


def test_check_sweep_refuses_overrides():
    assert_bad_case(graindamp("check", FIG6, "--set", "drive.gamma=2"), "--set", "[set]")


def test_check_of_a_fifo_or_device_case_file_exits_2_at_once(tmp_path):
    import os
    import subprocess
    import sys
    fifo = tmp_path / "case.toml"
    os.mkfifo(fifo)
    for path in (fifo, "/dev/zero"):
        r = subprocess.run([sys.executable, "-m", "coupling.cli", "check", str(path)], capture_output=True,
                           text=True, timeout=60)
        assert r.returncode == 2, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and "only a regular file" in r.stderr, r.stderr


# -- values that passed check and then crashed or hung run (hardening issue, item 9) ---------


@pytest.mark.parametrize("override, needles", [
    ("dem.settle_time=0", ["dem.settle_time = 0", "(0, 60]"]),
    ("dem.record_rate=150", ["dem.record_rate = 150", "must be in [300, "]),
    ("acoustic.band_edges=[20.0,20e3,200e3]", ["acoustic.band_edges", "< acoustic.f_max = 150000 Hz"]),
    ("particles.total_mass=1e300", ["particles.total_mass = 1e+300", "particles"]),
])
def test_check_refuses_what_run_could_not_do(override, needles):
    proc = graindamp("check", QUICKSTART, "--set", override)
    assert_bad_case(proc, *needles)
    assert len(proc.stderr.strip()) <= len("error: ") + 200


def test_check_refuses_a_cuda_device_this_machine_lacks():
    import warp as wp

    from coupling.case import cuda_device_count

    proc = graindamp("check", QUICKSTART, "--set", 'dem.device="cuda"')
    if cuda_device_count() == 0:
        # one line: Warp's banner and its missing-driver warning are held back
        assert_bad_case(proc, "dem.device", "no CUDA device")
    else:
        assert proc.returncode == 0 and "device cuda" in proc.stdout and "Warp" not in proc.stdout
        assert wp.get_cuda_device_count() > 0


def test_check_warns_of_a_cost_of_years():
    proc = graindamp("check", STATE_E, "--set", "dem.time_step_fraction=1e-6")
    assert proc.returncode == 0, proc.stderr
    warning = [line for line in proc.stdout.splitlines() if line.startswith("  - the DEM alone")]
    assert len(warning) == 1 and "years" in warning[0]
    assert "years" in next(line for line in proc.stdout.splitlines() if line.startswith("cost"))


def test_name_gives_a_variant_its_own_folder(fake_pipeline, tmp_path):
    assert cli.main(["run", str(QUICKSTART), "--out", str(tmp_path), "--set", "drive.gamma=2.5",
                     "--name", "quickstart_g2.5"]) == 0
    (case, out_dir), = fake_pipeline
    assert case.name == "quickstart_g2.5" and case.drive.gamma == 2.5


@pytest.mark.parametrize("name", ["../escape", "a b", 'quote"d', ""])
def test_a_name_that_is_no_folder_name_exits_2(fake_pipeline, capsys, name):
    assert cli.main(["run", str(QUICKSTART), "--name", name]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: case.name") and not fake_pipeline
