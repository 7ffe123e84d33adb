"""Atomic directory writes: fill a temporary sibling, then move it into place with one rename.

Used by ``impulsekit derive`` (a model folder) and ``impulsekit export-c`` (a C package): a
failure or an interrupt leaves either the old directory or the new one, never a half-written one.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_directory(out_dir: str | os.PathLike) -> Iterator[Path]:
    """Yield an empty temporary directory beside ``out_dir``; on success it replaces ``out_dir`` whole.

    An existing ``out_dir`` is renamed aside, the new one renamed into place, and the old one
    removed. On any exception the temporary directory is removed and ``out_dir`` is untouched.

    Parameters
    ----------
    out_dir : str or os.PathLike
        The destination directory.

    Yields
    ------
    pathlib.Path
        The temporary directory to fill.
    """
    out = Path(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        yield tmp
        os.chmod(tmp, 0o755)
        if out.exists():
            old = out.with_name(f".{out.name}.old.{os.getpid()}")
            out.rename(old)
            tmp.rename(out)
            shutil.rmtree(old)
        else:
            tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
