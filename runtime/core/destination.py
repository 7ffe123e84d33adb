"""The one check every file a command writes goes through, wherever its path came from.

A path reaches a command from an option (``--csv``, ``--plot``, ``--out``), from a file the
user gave it (a sweep file's ``output``) or from a default. Before anything is written, each
goes through :func:`check_output`, which refuses, in one line naming the path:

* an input of the same run (the file itself, or the same file reached through a link or
  another spelling: a measurement is never overwritten by its own analysis);
* a symbolic link, a directory, a path that runs through a file, a name longer than the file
  system takes;
* an existing file impulsekit did not write, or one it wrote that has changed since.

"Wrote" is proven, never guessed from a name: each folder a command writes into keeps a record,
``.impulsekit-outputs.json``, of the files it wrote there and the sha256 of each
(:func:`record_outputs`, after the write). A file is replaced only when the record lists it with
its present bytes. A file a command appends to (a sweep's results) is recognised by its own
content instead (``ours=``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from impulsekit.core.artifact import file_sha256
from impulsekit.core.errors import OutputError

RECORD = ".impulsekit-outputs.json"
"""The record, in each folder written into, of the files impulsekit wrote there (name -> sha256)."""

_NAME_MAX = 255  # bytes of one path component on the file systems in use (ext4, xfs, btrfs, tmpfs, APFS)


def _record(folder: Path) -> dict[str, str]:
    path = folder / RECORD
    try:
        if path.is_symlink() or not path.is_file():
            return {}
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    files = doc.get("files") if isinstance(doc, dict) else None
    return {k: v for k, v in files.items() if isinstance(k, str) and isinstance(v, str)} if isinstance(files, dict) else {}


def written_by_us(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a file impulsekit wrote, unchanged since (its folder's record says so).

    Parameters
    ----------
    path : str or path-like
        The file.

    Returns
    -------
    bool
        True when the folder's :data:`RECORD` lists the file with its present sha256.
    """
    p = Path(path)
    try:
        return p.is_file() and not p.is_symlink() and _record(p.parent).get(p.name) == file_sha256(p)
    except OSError:
        return False


def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


def check_output(path: str | os.PathLike, what: str, inputs: Iterable[str | os.PathLike] = (),
                 ours: Callable[[Path], bool] | None = None) -> Path:
    """Refuse a path a command may not write (see the module docstring); nothing is touched.

    Parameters
    ----------
    path : str or path-like
        The file the command is about to write.
    what : str
        Where the path came from, for the message (``"--csv"``, ``"sweep.toml: output"``).
    inputs : iterable of path-like
        The files this run reads: the output may be none of them.
    ours : callable, optional
        ``ours(path)`` is True for an existing file of the command's own making recognised by its
        content (a results file appended to); without it only the folder's record counts.

    Returns
    -------
    pathlib.Path
        ``path`` as a path.

    Raises
    ------
    OutputError
        Naming ``what``, the path and the problem.
    """
    p = Path(path)
    for inp in inputs:
        if os.path.lexists(inp) and (os.path.lexists(p) and _same(p, Path(inp)) or os.path.abspath(p) == os.path.abspath(inp)):
            raise OutputError(f"{what} {p}: it is an input of this run ({inp}); choose another file (not overwritten)")
    if any(len(part.encode()) > _NAME_MAX for part in p.parts):
        raise OutputError(f"{what} {p}: a name in it is longer than {_NAME_MAX} bytes (the file system's limit)")
    if p.is_symlink():
        raise OutputError(f"{what} {p}: expected a file, got a symbolic link (not replaced)")
    if p.is_dir():
        raise OutputError(f"{what} {p}: expected a file name, got the directory {p}")
    for parent in p.parents:
        if os.path.lexists(parent):
            if not parent.is_dir():
                raise OutputError(f"{what} {p}: expected a folder path, got the file {parent} on the way")
            break
    if p.exists() and not written_by_us(p) and not (ours is not None and ours(p)):
        raise OutputError(f"{what} {p}: not replaced: it holds a file impulsekit did not write, or one changed since it did "
                          "(move it, or choose another name)")
    return p


def record_outputs(paths: Iterable[str | os.PathLike]) -> None:
    """Add the files just written to their folders' records (each record rewritten atomically).

    Parameters
    ----------
    paths : iterable of path-like
        Files this process has just written in full.

    Raises
    ------
    OutputError
        The record cannot be written (the files themselves stay).
    """
    by_folder: dict[Path, list[Path]] = {}
    for path in paths:
        p = Path(path)
        by_folder.setdefault(p.parent, []).append(p)
    for folder, files in by_folder.items():
        rec = _record(folder)
        rec = {k: v for k, v in rec.items() if (folder / k).is_file()}  # what is gone is forgotten
        for f in files:
            rec[f.name] = file_sha256(f)
        tmp = folder / f"{RECORD}.{os.getpid()}.tmp"
        try:
            tmp.write_text(json.dumps({"written_by": "impulsekit", "files": dict(sorted(rec.items()))}, indent=1) + "\n")
            os.replace(tmp, folder / RECORD)
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            raise OutputError(f"{folder / RECORD}: cannot record the files written: {exc.strerror or exc}") from None


@contextmanager
def atomic_file(path: str | os.PathLike, what: str = "") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; it becomes ``path`` only when the block succeeds.

    A full disk, a killed process or an exception leaves ``path`` as it was (absent, or the
    previous file) and no temporary behind: the file is either whole or not there. The
    temporary keeps ``path``'s suffix, so writers that pick a format by it (matplotlib) work.

    Parameters
    ----------
    path : str or path-like
        The file to write.
    what : str, optional
        Where the path came from, for the message (``"--csv"``).

    Yields
    ------
    pathlib.Path
        The temporary to write in full.

    Raises
    ------
    OutputError
        The write or the rename failed (disk full, a file size limit, permissions): one line
        naming the file; the temporary is removed.
    """
    final = Path(path)
    tmp = final.with_name(f".{final.stem}.{os.getpid()}.impulsekit-tmp{final.suffix}")
    try:
        yield tmp
        os.replace(tmp, final)
    except OSError as exc:
        raise OutputError(f"{what + ' ' if what else ''}{final}: cannot write it: {exc.strerror or exc} (nothing written)") from None
    finally:
        if os.path.lexists(tmp):
            tmp.unlink()


def check_folder_ours(folder: str | os.PathLike, what: str) -> Path:
    """Refuse to replace a folder unless everything in it is a file impulsekit wrote there, unchanged.

    For a command that writes a whole folder (``impulsekit paper --out``): a new or empty folder,
    or one holding only the files its record lists with their present bytes, may be replaced
    whole; anything else is the user's.

    Parameters
    ----------
    folder : str or path-like
        The destination folder.
    what : str
        Where the path came from, for the message (``"--out"``).

    Returns
    -------
    pathlib.Path
        ``folder`` as a path.

    Raises
    ------
    OutputError
        Naming the first entry impulsekit did not write (or that changed since).
    """
    out = Path(folder)
    if not out.is_dir() or out.is_symlink():
        return out
    for entry in sorted(out.iterdir()):
        if entry.name == RECORD and entry.is_file() and not entry.is_symlink():
            continue
        if entry.is_symlink() or not entry.is_file() or not written_by_us(entry):
            raise OutputError(f"{what} {out}: not replaced: it holds {entry.name}{'/' if entry.is_dir() else ''}, which impulsekit did not "
                              "write (or which changed since); choose a new folder")
    return out
