"""The folder a run writes, ``DIR/<name>/``: checked before compute, locked, and owned by the run.

- :func:`prepare` refuses an empty ``DIR``, a run folder that is a symbolic link, a file in the
  way (``DIR`` or ``DIR/<name>`` a file) and an existing folder that no graindamp run made;
  it creates the folder and proves it writable with a probe file. A folder that cannot take
  the outputs (read-only, no permission, a full disk) so fails before the compute, not after.
- :func:`lock` takes an exclusive, non-blocking ``flock`` on ``DIR/<name>/.lock`` for the
  whole run: a second run into the same folder is refused at once. The kernel drops the lock
  when its process dies, so a killed run never leaves a stale lock; the file itself stays
  (unlinking it would let two runs hold locks on two different files of that name).
- :func:`clear` removes what an earlier run left there (outputs, ``report/``, temporaries)
  except the names kept: the checkpoint that a resumed run continues from, and the lock.

Every refusal is an :class:`OutputError`, whose text is one line ``<path>: <cause>``.
"""

from __future__ import annotations

from contextlib import contextmanager
import errno
import fcntl
import os
from pathlib import Path
import shutil
import tempfile

LOCK_NAME = ".lock"
# what marks a folder as a graindamp run folder (a pickle checkpoint: runs of earlier versions)
_MARKERS = (LOCK_NAME, "manifest.json", "checkpoint.npz", "checkpoint.pkl")


class OutputError(OSError):
    """An output path that cannot be used; ``str()`` is ``<path>: <cause>``."""

    def __init__(self, path, cause: str):
        super().__init__(cause)
        self.path, self.cause = str(path), cause
        self.filename = self.path

    def __str__(self) -> str:
        return f"{self.path}: {self.cause}"

    def __reduce__(self):  # picklable (the message of a failed sweep point)
        return (type(self), (self.path, self.cause))


def cause(exc: BaseException) -> str:
    """The short reason of an OSError ("Permission denied"), else its text."""
    return getattr(exc, "strerror", None) or str(exc) or type(exc).__name__


def io_line(exc: OSError) -> str:
    """``<path>: <cause>`` for an OSError raised anywhere (the path when it names one)."""
    if isinstance(exc, OutputError):
        return str(exc)
    name = exc.filename
    if isinstance(name, bytes):
        name = os.fsdecode(name)
    return f"{name}: {cause(exc)}" if name else cause(exc)


def _file_in_the_way(path: Path) -> Path | None:
    """The nearest of ``path`` and its ancestors that exists, when it is not a folder."""
    for p in (path, *path.parents):
        if p.exists() or p.is_symlink():
            return None if p.is_dir() else p
    return None


def ensure_folder(folder: Path) -> Path:
    """Create ``folder`` (and its parents) and prove it writable with a probe file."""
    blocker = _file_in_the_way(folder)
    if blocker is not None:
        raise OutputError(blocker, "is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".probe.")
        try:
            os.write(fd, b"probe")
        finally:
            os.close(fd)
            os.unlink(probe)
    except OSError as exc:
        raise OutputError(folder, f"not writable ({cause(exc)})") from None
    return folder


def check_out_dir(out_dir) -> None:
    """Refuse an empty DIR: Path("") is the working directory, never what was meant."""
    if str(out_dir).strip() == "":
        raise OutputError('--out ""', "an empty output directory; give one, e.g. --out out")


def prepare(out_dir, name: str) -> Path:
    """``DIR/<name>``, created and proven writable; refused with an OutputError when unusable."""
    check_out_dir(out_dir)
    folder = Path(out_dir) / name
    if folder.is_symlink():
        # a run clears its folder: through a link it would clear whatever the link points at
        real = Path(os.path.realpath(folder))
        raise OutputError(folder, f"is a symbolic link (to {real}); a run clears its folder and does not "
                                  f"follow links: remove the link, or run with --out {real.parent}")
    ensure_folder(folder)
    with os.scandir(folder) as entries:
        names = {e.name for e in entries}
    if names and not names & set(_MARKERS):
        raise OutputError(folder, "holds files that no graindamp run wrote (no manifest.json, checkpoint.npz "
                                  "or .lock); a run clears its folder, so choose another --out or case.name")
    return folder


@contextmanager
def lock(folder, what: str = "run", name: str = LOCK_NAME):
    """Hold ``folder/<name>`` locked for the block; OutputError when another process holds it."""
    path = Path(folder) / name
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise OutputError(path, f"cannot create the lock file ({cause(exc)})") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise OutputError(path, f"cannot lock ({cause(exc)})") from None
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip()
            raise OutputError(Path(folder), f"another graindamp {what} is writing into this folder"
                                            + (f" (process {holder})" if holder.isdigit() else "")
                                            + f"; {path} is locked until it ends") from None
        # the holder's process id, for the message of the run that is refused
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        os.close(fd)  # closing drops the lock


def clear(folder, keep=()) -> list[str]:
    """Remove every entry of ``folder`` but the lock and the names in ``keep``; returns those removed."""
    keep = {LOCK_NAME, *keep}
    removed = []
    with os.scandir(folder) as entries:
        for entry in entries:
            if entry.name in keep:
                continue
            try:
                if entry.is_dir(follow_symlinks=False):
                    shutil.rmtree(entry.path)
                else:
                    os.unlink(entry.path)
            except OSError as exc:
                raise OutputError(entry.path, f"cannot remove this file of an earlier run ({cause(exc)})") from None
            removed.append(entry.name)
    return removed
