"""Atomic, recoverable directory writes: fill a hidden sibling, then swap it into place.

Used by ``impulsekit derive`` (a model folder) and ``impulsekit export-c`` (a C package). Beside
the destination ``DIR`` a writer makes only these names, each carrying its process id and a
random token::

    .DIR.new.PID.TOKEN   the folder being filled; removed on any failure
    .DIR.old.PID.TOKEN   the previous DIR, moved aside during the swap; removed after it

and each of them holds a marker file, ``.impulsekit-writer``, whose JSON names the same pid,
token and role: the proof that the folder is a writer's own. The marker is written before the
folder takes its name (into the staging folder as soon as it is made, into DIR just before DIR
is moved aside) and taken out once the folder is DIR again.

The swap is two renames (``DIR -> .DIR.old.PID.TOKEN``, ``.DIR.new.PID.TOKEN -> DIR``) and the
removal of the old folder. A writer killed at any moment (SIGKILL, power loss on a journaling
file system) leaves DIR as the old folder or the new one, or, between the two renames, no DIR
and the old one aside. :func:`recover`, run by a command that writes DIR before it starts (and
by nothing that only reads), settles what dead writers left:

* ``.DIR.old.PID.TOKEN`` with no DIR: the kill fell between the renames; the old folder is put
  back (rolled back: the new one was never in place);
* ``.DIR.old.PID.TOKEN`` beside DIR: the swap had finished; the old folder is removed;
* ``.DIR.new.PID.TOKEN``: an unfinished fill; removed;
* a marker left in DIR itself (killed just before moving DIR aside, or just after the new
  folder became DIR): removed.

Only a leftover that proves to be a writer's is touched: a folder (not a symbolic link) whose
marker names its pid, token and role. Anything else that merely looks like one (``.DIR.old.2019``
made by hand, a marker with another token) is left alone with a notice. Loading a model never
settles anything: a model folder missing because its writer was killed mid-swap is reported
with where the previous model lies.

A process counts as dead when ``kill(PID, 0)`` says no such process; names of live processes
belong to a writer at work and are left alone, and a second writer into the same DIR is refused
(:class:`~impulsekit.core.errors.OutputError`) instead of racing it. The short critical sections
(recover, check, start; the swap) hold an exclusive ``flock`` on the parent folder, so two
writers, or a writer and a loader, never interleave them. Limits: process ids are per machine
(and per pid namespace); a folder shared between machines or containers can mistake another
host's live writer for a dead one.

Test hook (tests only, never set it otherwise): ``IMPULSEKIT_TEST_SWAP_PAUSE=SECONDS`` sleeps
that long between the two renames, so that a test can kill a writer inside the swap window.
"""

from __future__ import annotations

import errno
import json
import logging
import os
import re
import secrets
import shutil
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from impulsekit.core.errors import OutputError

try:  # POSIX; elsewhere the critical sections run unlocked
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None

log = logging.getLogger(__name__)

SWAP_PAUSE_ENV = "IMPULSEKIT_TEST_SWAP_PAUSE"
"""Test-only: seconds to sleep between the two renames of a swap (see the module docstring)."""

_ACTIVE: set[str] = set()  # names this process is using now (its pid is alive, yet other names of it are stale)
_ACTIVE_LOCK = threading.Lock()


MARKER = ".impulsekit-writer"
"""The file in a writer's staging or moved-aside folder that proves the folder is its own."""


def _pattern(name: str) -> re.Pattern:
    return re.compile(rf"^\.{re.escape(name)}\.(?P<role>new|old)\.(?P<pid>\d+)\.(?P<token>[0-9a-f]{{16}})$")


def _write_marker(folder: Path, role: str, pid: int, token: str) -> None:
    text = json.dumps({"writer": "impulsekit", "role": role, "pid": pid, "token": token})
    fd = os.open(folder / MARKER, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o644)
    with os.fdopen(fd, "w") as f:
        f.write(text)


def _marker(folder: Path) -> dict | None:
    """The marker in ``folder`` (a real folder, a regular marker file), or None."""
    path = folder / MARKER
    try:
        if folder.is_symlink() or not folder.is_dir() or path.is_symlink() or not path.is_file() or path.stat().st_size > 4096:
            return None
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("writer") == "impulsekit" else None


def _owns(path: Path, role: str, pid: int, token: str) -> bool:
    """Whether ``path`` proves to be the ``role`` folder of writer ``pid`` with ``token``."""
    m = _marker(path)
    return m is not None and m.get("role") == role and m.get("pid") == pid and m.get("token") == token


def _alive(pid: int) -> bool:
    """Whether a process ``pid`` exists on this machine (one of another user counts)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # PermissionError: it exists, it is someone else's
        return True
    return True


def _stale(path: Path, pid: int) -> bool:
    if pid == os.getpid():
        with _ACTIVE_LOCK:
            return str(path) not in _ACTIVE
    return not _alive(pid)


@contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """Hold an exclusive advisory lock on ``folder`` (a directory) for the block."""
    if fcntl is None:  # pragma: no cover
        yield
        return
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


def _leftovers(out: Path) -> list[tuple[Path, str, int, str]]:
    """``(path, "new" | "old", pid, token)`` for every name beside ``out`` shaped as a writer's.

    The shape alone proves nothing: :func:`_owns` checks the marker before anything is touched."""
    pat = _pattern(out.name)
    found = []
    try:
        names = os.listdir(out.parent)
    except OSError:
        return []
    for name in sorted(names):
        m = pat.match(name)
        if m:
            found.append((out.parent / name, m.group("role"), int(m.group("pid")), m.group("token")))
    return found


def _stray_marker(out: Path) -> bool:
    """A dead writer's marker inside ``out`` itself: killed after marking DIR and before moving it
    aside, or after the new folder became DIR and before its marker was taken out."""
    m = _marker(out) if not out.is_symlink() else None
    return m is not None and m.get("role") in ("old", "new") and isinstance(m.get("pid"), int) and _stale(out, m["pid"])


def _settle(out: Path) -> list[int]:
    """Finish or roll back what dead writers left beside ``out`` (lock held).

    Returns the pids of live processes filling a staging folder for ``out``."""
    live = []
    for path, kind, pid, token in _leftovers(out):
        if not _stale(path, pid):
            if kind == "new":
                live.append(pid)
            continue
        if not _owns(path, kind, pid, token):  # shaped like a writer's name, but not proven one: never touched
            log.warning("%s: leaving %s alone (not a folder impulsekit made: no matching %s)", out, path.name, MARKER)
            continue
        if kind == "old" and not os.path.lexists(out):
            log.warning("%s: rolling back the interrupted replace of process %d", out, pid)
            path.rename(out)
            (out / MARKER).unlink()
        else:
            log.info("%s: removing %s left by process %d", out, path.name, pid)
            shutil.rmtree(path)
    if _stray_marker(out):
        (out / MARKER).unlink()
    return live


def recover(out_dir: str | os.PathLike, strict: bool = False) -> bool:
    """Settle an interrupted write of ``out_dir`` by dead processes (see the module docstring).

    Parameters
    ----------
    out_dir : path
        The destination folder (it need not exist).
    strict : bool
        Raise :class:`~impulsekit.core.errors.OutputError` when a leftover cannot be settled
        (e.g. a read-only folder); otherwise log it and carry on (what loading does).

    Returns
    -------
    bool
        True when something was rolled back or removed.
    """
    out = Path(out_dir)
    if not out.name or (not _leftovers(out) and not _stray_marker(out)):  # the common case: nothing to do, no lock taken
        return False
    try:
        with _locked(out.parent):
            before = len(_leftovers(out)) + _stray_marker(out)
            _settle(out)
            return len(_leftovers(out)) + _stray_marker(out) < before
    except OSError as exc:
        if strict:
            raise OutputError(f"{out}: cannot settle an interrupted write beside it: {exc.strerror or exc}") from None
        log.warning("%s: cannot settle an interrupted write beside it: %s", out, exc)
        return False


def interrupted(out_dir: str | os.PathLike) -> Path | None:
    """The previous ``out_dir`` a killed writer left aside, when ``out_dir`` itself is missing.

    Read-only: nothing is moved (a command that only reads reports it; the next write settles it).

    Parameters
    ----------
    out_dir : str or path-like
        The destination folder.

    Returns
    -------
    pathlib.Path or None
        The ``.DIR.old.PID.TOKEN`` folder of a dead writer that proves to be its own, or None.
    """
    out = Path(out_dir)
    if not out.name or os.path.lexists(out):
        return None
    for path, kind, pid, token in _leftovers(out):
        if kind == "old" and _stale(path, pid) and _owns(path, kind, pid, token):
            return path
    return None


def check_destination(out_dir: str | os.PathLike) -> Path:
    """Refuse destinations that can never be swapped.

    These are ``.``, the working folder or one of its parents, a file, a symbolic link, a path
    running through a file.

    Parameters
    ----------
    out_dir : str or path-like
        The destination folder.

    Returns
    -------
    pathlib.Path
        ``out_dir`` as a path.

    Raises
    ------
    OutputError
        The destination is one of those refused.
    """
    out = Path(out_dir)
    try:
        here, target = Path.cwd().resolve(), out.resolve()
    except OSError:  # the working folder is gone: only the name can be checked
        here = target = None
    above = target is not None and (target == here or target in here.parents)
    if above or not out.name or out.name in (".", ".."):
        what = "the current folder" if target is not None and target == here else "a folder above the current one" if above else "a path ending in .."
        raise OutputError(f"{out_dir}: expected a folder of its own to write into, got {what} (choose a new folder)")
    if out.is_symlink():
        raise OutputError(f"{out_dir}: expected a folder, got a symbolic link (not replaced)")
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out_dir}: expected a folder, got a file (not replaced)")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputError(f"{out_dir}: expected a folder path, got the file {parent} on the way")
            break
    return out


def _fail(out: Path, exc: OSError, existed: bool) -> OutputError:
    what = exc.strerror or str(exc)
    keep = "the previous folder is untouched" if existed else "nothing written"
    return OutputError(f"{out}: cannot write it: {what} ({keep})")


@contextmanager
def atomic_directory(out_dir: str | os.PathLike, check: Callable[[Path], None] | None = None) -> Iterator[Path]:
    """Yield an empty staging folder beside ``out_dir``; on success it replaces ``out_dir`` whole.

    Parameters
    ----------
    out_dir : path
        The destination folder; its parents are made as needed.
    check : callable, optional
        ``check(out_dir)`` raises when an existing ``out_dir`` must not be replaced (it holds
        something the caller did not make). Called before the staging folder is made and again,
        under the lock, just before the swap.

    Yields
    ------
    pathlib.Path
        The empty staging folder (a hidden sibling of ``out_dir``) to fill; it becomes
        ``out_dir`` when the block ends without an exception, and is removed otherwise.

    Raises
    ------
    OutputError
        The destination is refused (see :func:`check_destination`), another live process is
        writing it, or the file system failed (disk full, permissions): ``out_dir`` is untouched.
        Any other exception of the block also leaves ``out_dir`` untouched and is re-raised.
    """
    out = check_destination(out_dir)
    existed = out.exists()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with _locked(out.parent):
            live = _settle(out)
            if live:
                raise OutputError(f"{out}: another process (pid {live[0]}) is writing it; try again when it has finished (not touched)")
            if check is not None:
                check(out)
            token = secrets.token_hex(8)
            tmp = out.with_name(f".{out.name}.new.{os.getpid()}.{token}")
            with _ACTIVE_LOCK:
                _ACTIVE.add(str(tmp))
            os.mkdir(tmp, 0o700)
            _write_marker(tmp, "new", os.getpid(), token)
    except OSError as exc:
        raise _fail(out, exc, existed) from None
    try:
        yield tmp
        os.chmod(tmp, 0o755)
        _swap(out, tmp, check, token)
    except OSError as exc:
        raise _fail(out, exc, existed) from None
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
        with _ACTIVE_LOCK:
            _ACTIVE.discard(str(tmp))


def _swap(out: Path, tmp: Path, check: Callable[[Path], None] | None, token: str) -> None:
    """Move ``tmp`` into place at ``out`` (the previous ``out``, if any, aside and then removed)."""
    old = out.with_name(f".{out.name}.old.{os.getpid()}.{token}")
    with _ACTIVE_LOCK:
        _ACTIVE.add(str(old))
    try:
        _rename_into_place(out, tmp, old, check, token)
    finally:
        with _ACTIVE_LOCK:
            _ACTIVE.discard(str(old))


def _rename_into_place(out: Path, tmp: Path, old: Path, check: Callable[[Path], None] | None, token: str) -> None:
    with _locked(out.parent):
        if check is not None:
            check(out)
        moved = marked = False
        try:
            if os.path.lexists(out):
                _write_marker(out, "old", os.getpid(), token)  # DIR proves to be ours once it is aside
                marked = True
                out.rename(old)
                moved = True
            pause = os.environ.get(SWAP_PAUSE_ENV)
            if pause:
                time.sleep(float(pause))
            tmp.rename(out)
            (out / MARKER).unlink()  # the new DIR keeps nothing of the writer's (killed just before: recover removes it)
        except BaseException as exc:  # an error or Ctrl-C inside the window: put the old one back now
            if moved:
                old.rename(out)
            if marked:
                (out / MARKER).unlink(missing_ok=True)
            if isinstance(exc, OSError) and exc.errno in (errno.ENOTEMPTY, errno.EEXIST):
                raise OutputError(f"{out}: another process wrote it at the same moment; try again (not replaced)") from None
            raise
    if moved:
        shutil.rmtree(old, ignore_errors=True)
        if old.exists():  # e.g. a file in it we may not remove: the next write's recover() retries
            log.warning("%s: could not remove the previous folder %s", out, old)
