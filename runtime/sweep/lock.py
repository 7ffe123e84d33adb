"""One sweep at a time per results file: an exclusive lock on ``FILE.lock`` beside it.

The lock is ``flock`` on a small file holding the holder's process id. The operating system
releases it when its holder dies however it dies, so a killed sweep never leaves a stale
lock; the file itself is removed by a holder that ends normally. A second sweep asking for a
results file that is being written is refused with a :class:`SweepError` naming the file and
the holder's pid, instead of running every case a second time into the same file.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

from impulsekit.core.errors import Problem, SweepError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no lock
    fcntl = None


def lock_path(results: Path) -> Path:
    """The lock file of a results file: ``FILE.lock`` beside it.

    Parameters
    ----------
    results : pathlib.Path
        The results file.

    Returns
    -------
    pathlib.Path
        Its lock file.
    """
    return results.with_name(results.name + ".lock")


@contextlib.contextmanager
def results_lock(results: Path) -> Iterator[None]:
    """Hold the lock of ``results`` for the ``with`` block, or raise :class:`SweepError` if another sweep holds it.

    Parameters
    ----------
    results : pathlib.Path
        The results file to lock (its lock file is :func:`lock_path`).

    Yields
    ------
    None
        While the lock is held; the lock file is removed on exit.

    Raises
    ------
    SweepError
        If another sweep holds the lock (naming its pid), or the lock file cannot be made.
    """
    if fcntl is None:  # pragma: no cover
        yield
        return
    path = lock_path(results)
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise SweepError([Problem(str(results), "results file", "a place where its lock file can be made",
                                      f"{path.name}: {exc.strerror or exc}")]) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise SweepError([Problem(str(results), "results file", "no other sweep writing to it",
                                      f"a sweep running as pid {holder} (lock {path.name}); wait for it to end or give another --out")]) from None
        except BaseException:
            os.close(fd)
            raise
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the previous holder removed the file while we waited for it: lock the new one
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(path)  # still holding the lock: nobody else has it open locked
        os.close(fd)


def _holder(fd: int) -> str:
    """The pid written in a lock file held by another sweep ('unknown' if it has not written it yet)."""
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    except OSError:
        text = ""
    return text if text.isdigit() else "unknown"
