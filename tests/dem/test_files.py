"""dem.files: input files that a case names are read only when regular and small, and the
read finishes at once whatever the path names (a FIFO, a device, a directory, /proc)."""

import os
import threading

import pytest

from dem.files import read_regular_file


def finishes(call, seconds=10.0, unblock=None):
    """Run ``call`` in a thread; its result or exception, or a failure if it is still running
    after ``seconds`` (then ``unblock`` frees it, e.g. by opening a FIFO's writing end)."""
    out = {}

    def target():
        try:
            out["value"] = call()
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            out["error"] = exc

    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(seconds)
    if t.is_alive():
        if unblock is not None:
            unblock()
        pytest.fail(f"still running after {seconds} s: blocked or unbounded")
    return out


def open_writer(path):
    """Open a FIFO for writing and close it, which releases a reader blocked in open()."""
    def unblock():
        fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
        os.close(fd)
    return unblock


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_read_regular_file_returns_at_once_on_a_fifo(tmp_path):
    fifo = tmp_path / "bed.csv"
    os.mkfifo(fifo)
    out = finishes(lambda: read_regular_file(fifo, 1000), unblock=open_writer(fifo))
    assert isinstance(out.get("error"), ValueError) and "FIFO" in str(out["error"]), out


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_read_regular_file_refuses_devices_directories_and_big_files(tmp_path):
    for path, needle in (("/dev/zero", "character device"), (tmp_path, "directory"),
                         (tmp_path / "absent", "no such file")):
        with pytest.raises(ValueError, match=needle):
            read_regular_file(path, 1000)
    big = tmp_path / "big"
    big.write_bytes(b"x" * 1001)
    with pytest.raises(ValueError, match="above the limit of 1000 bytes"):
        read_regular_file(big, 1000)
    assert read_regular_file(big, 1001) == b"x" * 1001
    # files under /proc say they hold 0 bytes: the read itself must stop at the cap
    if os.path.exists("/proc/self/status"):
        with pytest.raises(ValueError, match="more than the limit of 10 bytes"):
            read_regular_file("/proc/self/status", 10)
