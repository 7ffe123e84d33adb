"""A ``.xacro`` robot description expanded to URDF with the ``xacro`` package (the optional extra ``impulsekit[xacro]``).

xacro (the ROS tool, published on PyPI, no ROS install needed) does the macro work: ``<xacro:arg>``
with values given as ``--xacro-arg name:=value``, ``<xacro:include>``, properties, macros and
``${...}`` expressions. Its one link to ROS is ``$(find pkg)``, which it resolves through
ROS 2's package index; here it is resolved through ``--package-path pkg=DIR`` (a folder that is
the package) and then ``ROS_PACKAGE_PATH`` (folders holding packages, each ``<DIR>/<pkg>``), so
a description copied out of its ROS workspace still expands. What cannot be expanded (an
include that is not found, an undefined property or argument, a ``${...}`` left in the result)
is one line naming it. The expanded URDF is then read as any URDF is
(:mod:`~impulsekit.modeling.spec.urdf`); nothing is written to disk.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
from pathlib import Path

from impulsekit.modeling.spec.checks import Collector

XACRO_EXTRA = "the xacro package (pip install 'impulsekit[xacro]') to expand .xacro files"
_UNEXPANDED = re.compile(r"\$\{[^}]*\}|\$\([^)]*\)")


def is_xacro(path: Path) -> bool:
    """Whether ``path`` names a xacro file (``robot.xacro``, ``robot.urdf.xacro``).

    Parameters
    ----------
    path : pathlib.Path
        The file.

    Returns
    -------
    bool
        True for a ``.xacro`` suffix.
    """
    return path.suffix.lower() == ".xacro"


def find_package(pkg: str, package_paths: dict[str, str | Path]) -> Path | None:
    """The folder of ROS package ``pkg``: ``package_paths[pkg]``, else ``<DIR>/<pkg>`` (or ``DIR`` itself named ``pkg``) of ``ROS_PACKAGE_PATH``.

    Parameters
    ----------
    pkg : str
        The package name in ``$(find pkg)``.
    package_paths : dict of str to path
        ``--package-path pkg=DIR`` given on the command line.

    Returns
    -------
    pathlib.Path or None
        The package folder, or None when it is not found.
    """
    if pkg in package_paths:
        return Path(package_paths[pkg])
    for d in filter(None, os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)):
        root = Path(d)
        if root.name == pkg and root.is_dir():
            return root
        if (root / pkg).is_dir():
            return root / pkg
    return None


class _NotFound(Exception):
    pass


def expand_xacro(col: Collector, fld: str, path: Path, args: dict[str, str] | None = None,
                 package_paths: dict[str, str | Path] | None = None) -> bytes | None:
    """The URDF text ``path`` expands to, or None with one problem naming what did not expand.

    Parameters
    ----------
    col : Collector
        Gathers the problem.
    fld : str
        The field naming the file in messages.
    path : pathlib.Path
        The ``.xacro`` file.
    args : dict of str to str, optional
        Values of its ``<xacro:arg>`` (``--xacro-arg name:=value``).
    package_paths : dict of str to path, optional
        Package folders for ``$(find pkg)`` (``--package-path pkg=DIR``), before ``ROS_PACKAGE_PATH``.

    Returns
    -------
    bytes or None
        The expanded URDF (UTF-8).
    """
    if not path.is_file():
        col.add(fld, "an existing xacro file", f"{path} (no such file)")
        return None
    try:
        import xacro
        import xacro.substitution_args as subst
    except ImportError:
        col.add_text(fld, XACRO_EXTRA, "xacro is not installed")
        return None
    paths = dict(package_paths or {})
    missing: list[str] = []

    def find(pkg: str) -> str:
        found = find_package(pkg, paths)
        if found is None:
            missing.append(pkg)
            raise _NotFound(pkg)
        return str(found)

    # xacro resolves $(find) through ROS 2's ament index only: its resolver is swapped for the
    # package paths above while this file expands, and put back after
    saved = subst._eval_find, subst._eval_dict.get("find")
    subst._eval_find, subst._eval_dict["find"] = find, find
    noise = io.StringIO()
    try:
        with contextlib.redirect_stderr(noise), contextlib.redirect_stdout(noise):  # xacro prints its own location lines
            doc = xacro.process_file(str(path), mappings={k: str(v) for k, v in (args or {}).items()})
        text = doc.toxml()
    except Exception as exc:  # xacro raises XacroException (wrapping ours), and the errors of the expressions it evaluates
        if missing:
            pkg = missing[0]
            col.add_text(f"{fld}: $(find {pkg})", f"a package folder (--package-path {pkg}=DIR, or a folder of "
                         f"ROS_PACKAGE_PATH holding {pkg}/)", "not found")
            return None
        msg = " ".join(str(exc).split()) or type(exc).__name__
        col.add_text(fld, "a xacro file that expands (its includes found, every property and argument defined)", msg)
        return None
    finally:
        subst._eval_find = saved[0]
        if saved[1] is not None:
            subst._eval_dict["find"] = saved[1]
    left = _UNEXPANDED.search(text)
    if left is not None:
        col.add_text(fld, "a xacro file that expands completely", f"{left.group(0)} left unexpanded in the result")
        return None
    return text.encode("utf-8")
