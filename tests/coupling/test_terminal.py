"""`graindamp run` in an interactive terminal: the progress bars, settle included.

The settle bar has no total; tqdm gives such a bar no truth value, and a run that had to
settle a new bed crashed on it (only with a terminal, which no other test has)."""

import os
import pty
import select
import subprocess
import sys

from coupling.case import resolve_case
from coupling.pipeline import run_case

from tests.coupling.test_pipeline import small_case

CASE_TOML = """
[case]
name = "tty"
seed = 5
physics = ["dem"]
fidelity = "fast"
[particles]
material = "steel_304"
diameter = 2.0e-3
count = 30
[container]
material = "pmma"
inner_diameter = 14.0e-3
inner_height = 12.0e-3
wall_thickness = 3.0e-3
lid = true
[drive]
frequency = 100.0
gamma = 3.0
transient_periods = 1
analysis_periods = 1
[dem]
settle_time = 0.05
"""


def _run_in_pty(argv, env, cwd, timeout=300.0):
    """Run argv with stdin, stdout and stderr on a pseudo-terminal; (exit status, output)."""
    master, slave = pty.openpty()
    proc = subprocess.Popen(argv, stdin=slave, stdout=slave, stderr=slave, env=env, cwd=cwd, close_fds=True)
    os.close(slave)
    chunks = []
    try:
        while True:
            ready, _, _ = select.select([master], [], [], timeout)
            if not ready:
                proc.kill()
                raise AssertionError("no output from the terminal run for %.0f s" % timeout)
            try:
                data = os.read(master, 4096)
            except OSError:  # EIO: the child closed the terminal
                break
            if not data:
                break
            chunks.append(data)
    finally:
        os.close(master)
    return proc.wait(timeout=timeout), b"".join(chunks).decode(errors="replace")


def test_run_in_a_terminal_settles_a_new_bed_with_progress(tmp_path):
    case = tmp_path / "tty.toml"
    case.write_text(CASE_TOML)
    env = dict(os.environ, GRAINDAMP_CACHE=str(tmp_path / "cache"))  # an empty cache: the bed must settle
    rc, out = _run_in_pty([sys.executable, "-m", "coupling.cli", "run", str(case), "--out", str(tmp_path / "out")],
                          env, os.getcwd())
    assert rc == 0, out
    assert "Traceback" not in out, out
    assert "settle" in out and "analysis" in out, out  # the bars were drawn
    assert (tmp_path / "out" / "tty" / "energy.nc").is_file()


def test_api_with_progress_settles_a_new_bed(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("GRAINDAMP_CACHE", str(tmp_path / "cache"))
    c = small_case("api_progress")
    c["particles"]["count"] = 30
    c["dem"]["settle_time"] = 0.05
    r = run_case(resolve_case(c), tmp_path / "out", progress=True)
    assert r.manifest["status"] == "ok"
    assert "settle" in capsys.readouterr().err
