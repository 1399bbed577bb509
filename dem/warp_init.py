"""Warp's start-up, quiet on the CPU.

Warp prints a banner and a line per loaded module at INFO, and its native library writes a
CUDA-driver warning to stderr when it finds no driver. A CPU run needs neither: the log level
is WARNING from import on, and :func:`init` starts Warp with the process's stderr closed for
the moment of start-up when the device asked for is the CPU. A CUDA run starts Warp as is,
so a missing driver is still reported where it matters; :func:`cuda_device_count` asks
quietly, for a case check that must stay one line.
"""

from __future__ import annotations

import contextlib
import os
import sys

import warp as wp

wp.config.log_level = wp.LOG_WARNING
wp.config.quiet = True


@contextlib.contextmanager
def _stderr_closed():
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no stderr to close
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def init(device: str = "cpu") -> None:
    """Start Warp once (later calls return at once)."""
    if wp._src.context.runtime is not None:
        return
    if str(device).startswith("cpu"):
        with _stderr_closed():
            wp.init()
    else:
        wp.init()


def cuda_device_count() -> int:
    """CUDA devices Warp can use here; asking starts Warp quietly (a case check must stay one line)."""
    init("cpu")
    return int(wp.get_cuda_device_count())
