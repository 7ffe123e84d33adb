"""Where models are found: a path, a name on the search path, or a bundled model.

A name is looked up, in order, in each folder of ``$IMPULSEKIT_PATH`` (separated by
``os.pathsep``), in ``./generated``, and among the models bundled with the package
(``impulsekit.generated``, found through the package itself, so a folder of the working
directory can never shadow them). The first folder holding ``<name>/manifest.json`` wins.
Nothing here reads more than the existence of ``manifest.json``; verification is
:func:`impulsekit.core.artifact.read_manifest`'s job. Looking up never moves or removes
anything: a model folder that is missing because a derive was killed while replacing it is an
error naming where the previous model lies (the next derive into it puts it back,
:func:`impulsekit.core.atomic.recover`).
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from impulsekit.core.artifact import MANIFEST
from impulsekit.core.atomic import interrupted
from impulsekit.core.errors import ArtifactError

log = logging.getLogger(__name__)

ENV_PATH = "IMPULSEKIT_PATH"


def bundled_dir() -> Path:
    """The folder of the models that ship with the package.

    Returns
    -------
    pathlib.Path
        ``impulsekit.generated``'s folder.
    """
    return Path(str(resources.files("impulsekit.generated")))


def search_path() -> list[tuple[str, Path]]:
    """The folders searched for a model name, first wins.

    Returns
    -------
    list of tuple of (str, pathlib.Path)
        ``(origin, folder)`` pairs: ``$IMPULSEKIT_PATH`` entries, ``./generated``, the bundled models.
    """
    roots: list[tuple[str, Path]] = []
    for entry in os.environ.get(ENV_PATH, "").split(os.pathsep):
        if entry:
            roots.append((ENV_PATH, Path(entry)))
    roots.append(("./generated", Path("generated")))
    roots.append(("bundled", bundled_dir()))
    return roots


def _models_in(folder: Path) -> list[str]:
    try:
        return sorted(p.name for p in folder.iterdir() if (p / MANIFEST).is_file())
    except OSError:
        return []


def bundled_models() -> list[str]:
    """Names of the bundled models.

    Returns
    -------
    list of str
        Sorted model names.
    """
    return _models_in(bundled_dir())


@dataclass(frozen=True)
class Found:
    """One model folder on the search path.

    Parameters
    ----------
    name : str
        The model's name.
    path : pathlib.Path
        Its folder.
    origin : str
        Which search-path entry it came from.
    wins : bool
        True when a lookup of ``name`` finds this folder (first on the path).
    """

    name: str
    path: Path
    origin: str  # "IMPULSEKIT_PATH", "./generated" or "bundled"
    wins: bool  # False when an earlier folder of the search path holds a model of the same name


def visible_models() -> list[Found]:
    """Every model on the search path, in search order, with which one wins per name.

    Returns
    -------
    list of Found
        One entry per model folder.
    """
    seen: set[str] = set()
    out: list[Found] = []
    for origin, folder in search_path():
        for name in _models_in(folder):
            out.append(Found(name, (folder / name).resolve(), origin, name not in seen))
            seen.add(name)
    return out


def _present(folder: Path) -> bool:
    """Whether ``folder`` holds a model; a model hidden by a derive killed mid-swap is an error
    naming where the previous one lies (loading reads, it never moves or removes anything)."""
    if (folder / MANIFEST).is_file():
        return True
    aside = interrupted(folder)  # one listdir when nothing was left behind
    if aside is not None:
        raise ArtifactError(f"{folder}: missing: a derive into it was killed while replacing it, and the previous model is in "
                            f"{aside}; the next `impulsekit derive ... --out {folder}` puts it back first (or move it back yourself)")
    return False


def resolve(name_or_path: str | os.PathLike) -> Path:
    """A model folder from a path, or from a name on the search path (see the module docstring).

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A folder path or a model name.

    Returns
    -------
    pathlib.Path
        The model folder (holding ``manifest.json``).

    Raises
    ------
    ArtifactError
        Nothing of that name is found.
    """
    p = Path(name_or_path)
    s = str(name_or_path)
    if "/" not in s and os.sep not in s and s not in (".", ".."):
        # a bare name is a model name: the search path decides, as `impulsekit models` shows; a folder
        # of that name here is used only when no model has the name (give ./NAME to prefer it)
        for origin, folder in search_path():
            cand = folder / s
            if _present(cand):
                if cand.resolve() != p.resolve() and (p / MANIFEST).is_file():
                    log.warning("%s: the model on the search path is used (%s: %s); ./%s here is another model of that name: "
                                "give ./%s to use it", s, origin, cand, s, s)
                return cand
    if _present(p):
        return p
    if p.exists():
        raise ArtifactError(f"{p}: no {MANIFEST}; not a generated model directory (run impulsekit derive SPEC)")
    known = ", ".join(sorted({f.name for f in visible_models()})) or "none"
    raise ArtifactError(f"unknown model {s!r}: not a model folder and not found on the search path (known: {known}; see impulsekit models)")
