"""Bounded reads of input files that a user's case names (packing CSVs, base cases of sweeps).

A path in a case file may point anywhere: at ``/dev/zero`` (endless), at a FIFO (an open for
reading blocks until a writer comes), at a directory, at a huge file. :func:`read_regular_file`
accepts only a regular file of at most a given size, and finishes in bounded time on anything
else: the type is checked with ``os.stat`` before opening, so a device is never opened, then the
file is opened non-blocking and checked again with ``fstat`` on the descriptor, so a FIFO swapped
in between cannot block the open or the read, and the read stops one byte past the cap, so a
file that grows while it is read cannot grow the memory either.

Problems are raised as :class:`ValueError` with a one-line reason that does not repeat the path
(callers put the path, or the key that named it, in front).
"""

import os
import stat

__all__ = ["read_regular_file"]

# O_NONBLOCK does not exist on Windows, where FIFOs of this kind do not either
_OPEN_FLAGS = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0)
_CHUNK = 1 << 20

_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _size_text(n: int) -> str:
    return f"{n / 2**20:.4g} MiB" if n >= 2**20 else f"{n} bytes"


def _require_regular(info: os.stat_result, max_bytes: int) -> None:
    if not stat.S_ISREG(info.st_mode):
        kind = next((name for test, name in _KINDS if test(info.st_mode)), "not a plain file")
        raise ValueError(f"is {kind}; only a regular file is accepted")
    if info.st_size > max_bytes:
        raise ValueError(f"is {_size_text(info.st_size)}, above the limit of {_size_text(max_bytes)} for this file")


def _os_problem(exc: Exception) -> ValueError:
    if isinstance(exc, FileNotFoundError):
        return ValueError("no such file")
    return ValueError(f"cannot read: {getattr(exc, 'strerror', None) or exc}")


def read_regular_file(path, max_bytes: int) -> bytes:
    """The bytes of the regular file ``path``, which may hold at most ``max_bytes``.

    Raises ValueError (a one-line reason) for a missing or unreadable path, a directory, FIFO,
    device or socket, and a file above ``max_bytes`` (by its size, or by what a read returns:
    files under /proc report size 0).
    """
    try:
        before = os.stat(path)
    except (OSError, ValueError) as exc:  # ValueError: an embedded NUL in the path
        raise _os_problem(exc) from None
    _require_regular(before, max_bytes)
    try:
        fd = os.open(path, _OPEN_FLAGS)
    except OSError as exc:
        raise _os_problem(exc) from None
    try:
        _require_regular(os.fstat(fd), max_bytes)
        chunks, total = [], 0
        while total <= max_bytes:
            block = os.read(fd, min(_CHUNK, max_bytes + 1 - total))
            if not block:
                break
            chunks.append(block)
            total += len(block)
        if total > max_bytes:
            raise ValueError(f"holds more than the limit of {_size_text(max_bytes)} for this file")
        return b"".join(chunks)
    except OSError as exc:
        raise _os_problem(exc) from None
    finally:
        os.close(fd)
