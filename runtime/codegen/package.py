"""The C package as files: :func:`render` (every file's text, and ``export.json``) and writing it to a folder.

The stages run alone, like the rest of the pipeline: :func:`impulsekit.codegen.plan.plan_export`
fixes names and signatures; :func:`render` turns a plan into ``{file name: text}``, deterministic
(byte-identical for the same model, prefix, function list and origin: no time stamps, no paths);
:func:`write_package` writes the files atomically (:mod:`impulsekit.core.atomic`);
:func:`export_package` runs all three on a :class:`impulsekit.core.artifact.ModelArtifact`.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from dataclasses import replace
from pathlib import Path

import casadi as ca

from impulsekit.codegen.ctext import casadi_units
from impulsekit.codegen.escape import c_identifier
from impulsekit.codegen.plan import STEP, ExportPlan, plan_export
from impulsekit.codegen.render import render_common, render_header, render_unit, unit_name
from impulsekit.codegen.usage import render_example, render_makefile, render_readme
from impulsekit.core.artifact import ModelArtifact
from impulsekit.core.atomic import atomic_directory
from impulsekit.core.errors import ExportError

log = logging.getLogger(__name__)

EXPORT_FORMAT = 1
EXPORT_JSON = "export.json"
GENERATED_BY = "impulsekit export-c"
"""``export.json``'s ``generated_by`` of a package that ``impulsekit export-c`` may replace."""


def render(plan: ExportPlan) -> dict[str, str]:
    """Every file of the package as ``{name: text}``, deterministic for the same plan.

    Parameters
    ----------
    plan : ExportPlan
        The export plan (:func:`impulsekit.codegen.plan.plan_export`).

    Returns
    -------
    dict of str to str
        ``<prefix>.h``, the library's units ``<prefix>.c`` (common) and ``<prefix>_<function>.c``
        (one per function), ``example.c``, ``Makefile``, ``README.md`` and ``export.json`` (which
        lists the others' sha256 and, under ``sources``, the library's units).
    """
    units = casadi_units(plan)
    sizes = units.sizes
    files = {f"{plan.prefix}.h": render_header(plan, sizes, units.prototypes), unit_name(plan): render_common(plan, units.common)}
    for cf in plan.functions:
        files[unit_name(plan, cf)] = render_unit(plan, cf, units.functions[cf.name], sizes)
    sources = list(files)[1:]
    files.update({"example.c": render_example(plan), "Makefile": render_makefile(plan), "README.md": render_readme(plan, sizes)})
    if plan.loop:
        from impulsekit.codegen.loop import loop_makefile, render_loop

        files["loop.c"] = render_loop(plan)
        files["Makefile"] += "\n" + loop_makefile(plan)
    info = {
        "format": EXPORT_FORMAT,
        "generated_by": f"impulsekit {plan.origin} (generated, do not edit)",
        "model": plan.model,
        "prefix": plan.prefix,
        "spec_sha256": plan.spec_sha256,
        "tools": plan.tools,
        "casadi_codegen": ca.__version__,
        "functions": {
            cf.name: {
                "symbol": cf.symbol,
                "casadi_symbol": cf.casadi_symbol,
                "work": sizes[cf.casadi_symbol].sz_w,
                "sz_arg": sizes[cf.casadi_symbol].sz_arg,
                "sz_res": sizes[cf.casadi_symbol].sz_res,
                "instructions": cf.instructions,
                "inputs": [{"name": a.name, "shape": [a.rows, a.cols], "unit": a.unit} for a in cf.inputs],
                "outputs": [{"name": a.name, "shape": [a.rows, a.cols], "unit": a.unit} for a in cf.outputs],
            }
            for cf in plan.functions
        },
        "sources": sources,
        **({"precision": plan.precision} if plan.precision != "double" else {}),  # absent: double (the default's bytes stay)
        **({"checks": True} if plan.checks else {}),
        **({"work": "caller"} if plan.caller_work else {}),
        "files": {name: hashlib.sha256(text.encode()).hexdigest() for name, text in sorted(files.items())},
    }
    files[EXPORT_JSON] = json.dumps(info, indent=2, sort_keys=True) + "\n"
    check_files(files)
    return files


FIXED_FILES = frozenset({"example.c", "loop.c", "Makefile", "README.md", EXPORT_JSON})
"""The package's files whose names do not come from the model (the others are ``<identifier>.c`` / ``.h``)."""


def check_files(files: dict[str, str]) -> None:
    """Every file name is fixed or a checked C identifier plus ``.c``/``.h``; every C file is ASCII.

    The last line of defence of :mod:`impulsekit.codegen.escape`'s rule: model text reaches a file
    name only as a C identifier, and the C only escaped (so as printable ASCII).

    Parameters
    ----------
    files : dict of str to str
        File name to text (:func:`render`).

    Raises
    ------
    ExportError
        A file name is neither, or a C file holds a character that is not ASCII.
    """
    for name in files:
        if name in FIXED_FILES:
            continue
        stem, dot, ext = name.rpartition(".")
        if not dot or ext not in ("c", "h"):
            raise ExportError(f"C package: file {name!r}: expected <identifier>.c or <identifier>.h")
        c_identifier(stem, f"C package: file {name!r}")
    for name, text in files.items():
        if name.endswith((".c", ".h")) and not text.isascii():
            raise ExportError(f"C package: {name}: expected ASCII C (model text is escaped), got a character that is not")


# ----------------------------------------------------------------------------- writing


def _is_export(path: Path) -> bool:
    try:
        info = json.loads((path / EXPORT_JSON).read_text())
    except (OSError, ValueError):
        return False
    return isinstance(info, dict) and str(info.get("generated_by", "")).startswith(GENERATED_BY)


def check_out_dir(out_dir: str | os.PathLike) -> Path:
    """``out_dir`` may be new, empty, or a previous export (replaced whole); anything else is refused.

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
    ExportError
        ``out_dir`` is a file, holds files of something other than an export, or its path runs
        through a file.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ExportError(f"--out {out}: expected a directory, got a file")
    if out.is_dir() and any(out.iterdir()) and not _is_export(out):
        raise ExportError(f"--out {out}: expected a new, empty or previously exported directory, got one with other files (not overwritten)")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ExportError(f"--out {out}: expected a directory path, got a file {parent} on the way")
            break
    return out


def write_package(files: dict[str, str], out_dir: str | os.PathLike) -> Path:
    """Write ``files`` into ``out_dir`` atomically (:mod:`impulsekit.core.atomic`): a staging sibling, then a swap.

    Parameters
    ----------
    files : dict of str to str
        File name to text (:func:`render`).
    out_dir : str or path-like
        The destination folder (see :func:`check_out_dir`).

    Returns
    -------
    pathlib.Path
        The package folder.

    Raises
    ------
    ExportError
        The destination is refused (:func:`check_out_dir`).
    OutputError
        The write failed or another process is writing it; ``out_dir`` is untouched.
    """
    out = check_out_dir(out_dir)
    with atomic_directory(out, check=check_out_dir) as tmp:  # re-checked under the lock, just before the swap
        for name, text in sorted(files.items()):
            (tmp / name).write_text(text)
    return out


def export_package(
    art: ModelArtifact,
    out_dir: str | os.PathLike,
    prefix: str | None = None,
    functions=None,
    precision: str = "double",
    checks: bool = False,
    step: bool = False,
    measure: bool = False,
    caller_work: bool = False,
    extras=(),
    loop: bool = False,
) -> Path:
    """Export the model ``art`` as a C package in ``out_dir`` (what ``impulsekit export-c`` writes).

    ``out_dir`` may be new, empty or a previous export.

    Parameters
    ----------
    art : ModelArtifact
        The model in memory.
    out_dir : str or path-like
        The destination folder.
    prefix : str, optional
        Prefix of every external C symbol (default: the model's name).
    functions : iterable of str, optional
        The functions to export (default: all).
    precision : {"double", "float"}, optional
        The C type of every real (``--precision``; default double).
    checks : bool, optional
        The typed API checks its inputs and returns documented codes (``--checks``).
    step : bool, optional
        Add the combined controller step ``<prefix>_step`` (:mod:`impulsekit.codegen.step`, ``--step``).
    caller_work : bool, optional
        casadi's intermediates in the caller's ``work`` array instead of on the stack (``--work caller``).
    loop : bool, optional
        Add ``loop.c`` and its Makefile target: a fixed-step computed-torque loop tracking a
        ``trajectory`` CSV on a simulated arm (:mod:`impulsekit.codegen.loop`, ``--loop``; serial models).
    extras : iterable of str, optional
        Functions built at export from the model's (:mod:`impulsekit.codegen.extras`, ``--extra``):
        ``spatial_jacobian``, ``coriolis``.
    measure : bool, optional
        Compile the package with the host compiler and state in the header what was measured
        (:mod:`impulsekit.codegen.measure`): a float package's error against double per function
        (always measured for ``precision="float"``), each entry point's stack and ``.text``.

    Returns
    -------
    pathlib.Path
        The package directory.

    Raises
    ------
    ExportError
        The destination is refused or the request is invalid (:func:`~impulsekit.codegen.plan.plan_export`).
    CompileError
        A measurement needs the host compiler and it fails or is missing.
    OutputError
        The write failed; nothing was changed.
    """
    check_out_dir(out_dir)  # fail before generating anything
    extras = list(dict.fromkeys(extras))
    if extras:
        from impulsekit.codegen.extras import with_extras

        art = with_extras(art, extras)
        if functions is not None:
            functions = [*functions, *extras]
    if step:
        from impulsekit.codegen.step import with_step

        art = with_step(art)
        if functions is not None:
            functions = [*functions, STEP]
    if loop and functions is not None:
        from impulsekit.codegen.loop import LOOP_FUNCTIONS

        functions = [*functions, *(n for n in LOOP_FUNCTIONS if n not in functions)]
    plan = plan_export(art, prefix=prefix, functions=functions, origin="export-c", precision=precision, checks=checks, caller_work=caller_work)
    if loop:
        from impulsekit.codegen.loop import check_loop

        plan = replace(plan, loop=True)
        check_loop(plan)
    if precision != "double" or measure:
        from impulsekit.codegen.measure import measured_plan

        plan = measured_plan(plan, render, errors=precision != "double", footprint=measure, closure=art.functions.get("closure"))
    path = write_package(render(plan), out_dir)
    log.info("exported %d functions of %s to %s (prefix %s)", len(plan.functions), plan.model, path, plan.prefix)
    return path
