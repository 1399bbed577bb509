"""Where and when a bench measurement was taken, for the header of the doc it writes.

Every generated doc names the date, the machine and the commit it was measured on, so a reader
can tell a stale table from a current one. Imported by the bench scripts; `make bench` skips
files whose name starts with an underscore.
"""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def commit(exclude: tuple[str, ...] = ()) -> str:
    """Short hash of HEAD, marked when tracked files (other than ``exclude``) differ from it."""
    try:
        git = lambda *a: subprocess.run(["git", "-C", str(ROOT), *a], capture_output=True, text=True,
                                        check=True).stdout.strip()
        head = git("rev-parse", "--short", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no", "--", ".",
                    *(f":(exclude){p}" for p in exclude))
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    return head + (" with uncommitted changes" if dirty else "")


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine(gpu: str | None = None) -> str:
    """CPU model, core count, GPU (or none) and the load when the measurement started."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{cpu_model()}, {os.cpu_count()} cores, {gpu or 'no GPU'}, "
            f"load {load:.1f} at start")


def stamp(script: str, gpu: str | None = None, exclude: tuple[str, ...] = ()) -> str:
    """One sentence for a doc's header: script, date, machine, commit."""
    return (f"Made by `{script}` on {datetime.date.today().isoformat()}, on {machine(gpu)}, "
            f"at commit {commit(exclude)}.")
