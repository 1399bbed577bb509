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
from tests.coupling.test_run_folder import case_file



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
    case = case_file(tmp_path, "tty", periods=1)
    env = dict(os.environ, GRAINDAMP_CACHE=str(tmp_path / "cache"))  # an empty cache: the bed must settle
    rc, out = _run_in_pty([sys.executable, "-m", "coupling.cli", "run", str(case), "--out", str(tmp_path / "out")],
                          env, os.getcwd())
    assert rc == 0, out
    assert "Traceback" not in out, out
    assert "settle" in out and "analysis" in out, out  # the bars were drawn
    assert "Warp" not in out and "Module " not in out, out  # Warp's chatter is silenced on the CPU
    assert (tmp_path / "out" / "tty" / "energy.nc").is_file()


def test_api_with_progress_settles_a_new_bed(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("GRAINDAMP_CACHE", str(tmp_path / "cache"))
    c = small_case("api_progress")
    c["particles"]["count"] = 30
    c["dem"]["settle_time"] = 0.05
    r = run_case(resolve_case(c), tmp_path / "out", progress=True)
    assert r.manifest["status"] == "ok"
    assert "settle" in capsys.readouterr().err


def _run_piped(tmp_path, *extra):
    case = case_file(tmp_path, "tty", periods=1)
    env = dict(os.environ, GRAINDAMP_CACHE=str(tmp_path / "cache"))
    return subprocess.run([sys.executable, "-m", "coupling.cli", *extra, "run", str(case), "--out", str(tmp_path / "out")],
                          env=env, capture_output=True, text=True, timeout=300)


def test_without_a_terminal_each_stage_logs_lines_and_warnings_are_one_line(tmp_path):
    r = _run_piped(tmp_path)
    assert r.returncode == 0, r.stderr
    # nothing from Warp: no banner, no module loads, no CUDA-driver warning
    assert "Warp" not in r.stdout + r.stderr and "Module " not in r.stdout + r.stderr, r.stdout + r.stderr
    lines = r.stderr.splitlines()
    assert "settle: settling a new bed (it is cached for later runs)" in lines
    assert "transient: 1 period" in r.stderr or "transient: 1 of 1 periods done (100 %)" in lines
    assert "analysis: 1 of 1 periods done (100 %)" in lines
    warns = [x for x in lines if x.startswith("warning:")]
    assert warns, r.stderr  # one period cannot be judged steady: the run says so
    assert not any(".py:" in x or "UserWarning" in x for x in lines), r.stderr
    assert r.stdout.strip() == f"outputs in {tmp_path / 'out' / 'tty'}"


def test_quiet_keeps_only_warnings(tmp_path):
    r = _run_piped(tmp_path, "-q")
    assert r.returncode == 0, r.stderr
    assert r.stderr and all(x.startswith("warning:") for x in r.stderr.splitlines()), r.stderr


def test_version():
    r = subprocess.run([sys.executable, "-m", "coupling.cli", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.startswith("graindamp ")


def test_log_lines_carry_the_time_left():
    import logging
    from coupling.progress import Progress
    t = [0.0]
    p = Progress(bars=False, every=1e9, clock=lambda: t[0])
    records = []
    handler = logging.Handler()
    handler.emit = lambda rec: records.append(rec.getMessage())
    log = logging.getLogger("graindamp")
    log.addHandler(handler)
    old = log.level
    log.setLevel(logging.INFO)
    try:
        for k in range(1, 41):
            t[0] = 2.0 * k  # 2 s a period
            p("analysis", k, 40, 0.0)
    finally:
        log.removeHandler(handler)
        log.setLevel(old)
    assert records[0] == "analysis: 40 periods"
    assert len(records) == 11  # the start, and one line per tenth
    assert records[1] == "analysis: 4 of 40 periods done (10 %), about 72 s left"
    assert records[-1] == "analysis: 40 of 40 periods done (100 %)"


def test_auto_stages_log_periods_done_the_interval_and_the_target():
    """An auto window: no time left (its end is its test's), the note on each line, and a
    last line when it stops before its cap; a bar in a terminal ends at the stop too."""
    import io
    import logging
    from coupling.progress import Progress
    records = []
    handler = logging.Handler()
    handler.emit = lambda rec: records.append(rec.getMessage())
    log = logging.getLogger("graindamp")
    log.addHandler(handler)
    old = log.level
    log.setLevel(logging.INFO)
    t = [0.0]
    p = Progress(bars=False, every=1e9, clock=lambda: t[0])
    try:
        for k in range(1, 31):
            t[0] = k
            stop = k == 30
            p("analysis", k, k if stop else 200, 0.0, f"<P_in> ±{60 / k:.2g} %, target ±2 %")
    finally:
        log.removeHandler(handler)
        log.setLevel(old)
    assert records[0] == "analysis: auto, at most 200 periods"
    assert records[1] == "analysis: 20 periods done of at most 200; <P_in> ±3 %, target ±2 %"
    assert records[-1] == "analysis: 30 periods done (stopped); <P_in> ±2 %, target ±2 %"
    assert not any("left" in r for r in records)

    import tqdm
    out = io.StringIO()
    real = tqdm.tqdm
    bars = Progress(bars=True)
    tqdm.tqdm = lambda **kw: real(**{**kw, "file": out})
    try:
        for k in range(1, 13):
            bars("analysis", k, k if k == 12 else 200, 0.0, "<P_in> ±1.9 %, target ±2 %")
    finally:
        tqdm.tqdm = real
    bar = bars.bars["analysis"]
    assert bar.n == bar.total == 12 and "target ±2 %" in out.getvalue()
