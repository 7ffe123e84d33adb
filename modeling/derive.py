"""derive: spec -> symbolic model -> closure -> casadi functions -> ``generated/<model>/``, as named stages.

Each stage can run alone, in this order (:data:`STAGES`):

1. :func:`check` the spec's size and the destination (nothing is derived into a folder that
   may not be replaced: :func:`~impulsekit.modeling.export.check_model_folder`);
2. :func:`symbolic`: the sympy KIC model (:class:`~impulsekit.modeling.symbolic.kic.SymbolicArm`),
   and a contact point some joint moves;
3. :func:`closure`: a closed chain's (or mimic joints') assembly, mobility and independent
   joints (:func:`~impulsekit.modeling.sx.closure.validate_closure`), None for a free chain;
4. :func:`functions`: the named casadi functions (:func:`~impulsekit.modeling.sx.functions.build_functions`);
5. :func:`~impulsekit.modeling.export.write_model`: functions, C package and manifest, swapped
   into place atomically.

:func:`derive` runs them all. The spec itself comes from
:func:`~impulsekit.modeling.spec.parse.load_spec`.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable
from pathlib import Path

import casadi as ca

from impulsekit.core.errors import Problem, SpecError
from impulsekit.modeling.export import check_model_folder, write_model
from impulsekit.modeling.spec import ArmSpec
from impulsekit.modeling.spec.armature import without_armature
from impulsekit.modeling.sx.closure import ClosureInfo, validate_closure
from impulsekit.modeling.sx.functions import build_functions, closure_functions
from impulsekit.modeling.symbolic.exact import closure_mpmath
from impulsekit.modeling.symbolic.kic import SymbolicArm

log = logging.getLogger(__name__)

STAGES = ("check", "symbolic", "closure", "functions", "write_model")
"""The stages :func:`derive` runs, in order (each a function of this module or of :mod:`~impulsekit.modeling.export`)."""

DEFAULT_MAX_JOINTS = 40
"""Largest model :func:`derive` accepts unless told otherwise (``--max-joints``; how derive's
time and memory grow with the joint count: ``bench/reports/scaling.md``)."""


def _quiet(message: str) -> None:
    pass


def check(spec: ArmSpec, out_dir: str | Path, max_joints: int | None = DEFAULT_MAX_JOINTS) -> Path:
    """Stage 1: the spec is small enough and ``out_dir`` may be written, before anything is derived.

    Parameters
    ----------
    spec : ArmSpec
        The validated spec.
    out_dir : str or pathlib.Path
        The model folder to write.
    max_joints : int or None, optional
        The most joints derived (None: no limit).

    Returns
    -------
    pathlib.Path
        ``out_dir``, checked.

    Raises
    ------
    SpecError
        More joints than ``max_joints``.
    OutputError
        ``out_dir`` holds something derive did not make.
    """
    if max_joints is not None and len(spec.joints) > max_joints:
        raise SpecError([Problem(spec.source or spec.name, "joints", f"at most {max_joints} joints (derive time and memory grow with the joint "
                                 "count; raise the limit with --max-joints N, or max_joints= in derive())",
                                 f"{len(spec.joints)}")])
    return check_model_folder(out_dir)


def symbolic(spec: ArmSpec, progress: Callable[[str], None] = _quiet) -> SymbolicArm:
    """Stage 2: the symbolic KIC model, whose contact point some joint moves.

    Parameters
    ----------
    spec : ArmSpec
        The validated spec.
    progress : callable, optional
        ``progress(message)``.

    Returns
    -------
    SymbolicArm
        The sympy model.

    Raises
    ------
    SpecError
        The contact point lies on the axis of every joint carrying it (its contact Jacobian is zero).
    """
    arm = SymbolicArm(spec, progress=progress)
    if arm.contact_jacobian().is_zero_matrix:
        c = spec.contact
        raise SpecError([Problem(spec.source or spec.name, "contact.xyz", "a contact point the joints can move",
                                 f"{list(c.xyz)} on {c.chain}/{c.link}, which lies on the axis of every joint carrying it (its contact Jacobian is zero)")])
    return arm


def closure(spec: ArmSpec, arm: SymbolicArm, progress: Callable[[str], None] = _quiet) -> ClosureInfo | None:
    """Stage 3: a constrained model's assembly, mobility and independent joints; None for a free chain.

    Parameters
    ----------
    spec : ArmSpec
        The validated spec.
    arm : SymbolicArm
        Its symbolic model (:func:`symbolic`).
    progress : callable, optional
        ``progress(message)``.

    Returns
    -------
    ClosureInfo or None
        The validated closure (loop closures or mimic joints), or None.

    Raises
    ------
    SpecError
        The closures do not assemble within the joint limits, over-constrain the mechanism, or the
        independent joints cannot drive them.
    """
    if not spec.constrained:
        return None
    progress("assembling the closure, mobility and independent joints")
    return validate_closure(spec, *closure_functions(arm), exact=closure_mpmath(arm))


def functions(spec: ArmSpec, arm: SymbolicArm, closed: ClosureInfo | None, progress: Callable[[str], None] = _quiet
              ) -> dict[str, tuple[ca.Function, dict]]:
    """Stage 4: every generated function, named, with its units (the table of :mod:`~impulsekit.modeling.sx.functions`).

    Parameters
    ----------
    spec : ArmSpec
        The validated spec (whether it derives ``inertia_power``).
    arm : SymbolicArm
        Its symbolic model.
    closed : ClosureInfo or None
        Its closure (:func:`closure`).
    progress : callable, optional
        ``progress(message)``.

    Returns
    -------
    dict of str to (casadi.Function, dict)
        The functions and their units, by name, for :func:`~impulsekit.modeling.export.write_model`.
    """
    return build_functions(arm, progress=progress, closure=closed, inertia_power=spec.derives_inertia_power)


def derive(
    spec: ArmSpec, out_dir: str | Path, progress: Callable[[str], None] | None = None, max_joints: int | None = DEFAULT_MAX_JOINTS,
    inertia_power: bool | None = None, armature: bool = True,
) -> Path:
    """The whole offline pipeline for a validated spec: every stage of :data:`STAGES` in turn.

    ``out_dir`` is checked and ``spec`` sized against ``max_joints`` (None: no limit) before
    anything is derived; ``progress(message)`` hears each stage.

    Parameters
    ----------
    spec : ArmSpec
        The validated spec (:func:`~impulsekit.modeling.spec.parse.load_spec`).
    out_dir : str or pathlib.Path
        The model folder to write.
    progress : callable, optional
        ``progress(message)``, called with a line per stage.
    max_joints : int or None, optional
        The most joints derived (:data:`DEFAULT_MAX_JOINTS`; derive time grows with the joint count).
    inertia_power : bool or None, optional
        Build the ``inertia_power`` function (True), leave it out (False), or as the spec's
        ``inertia_power`` key says (None: its value, or, when absent, at most
        :data:`~impulsekit.modeling.spec.types.INERTIA_POWER_MAX_JOINTS` moving joints). A value
        given here replaces the spec's, so the manifest's ``spec`` records it.
    armature : bool, optional
        Keep the joints' armature (reflected rotor inertia) in I* (default); False derives the
        link-only model (``--no-armature``; :func:`~impulsekit.modeling.spec.armature.without_armature`).

    Returns
    -------
    pathlib.Path
        The model folder.

    Raises
    ------
    SpecError
        More joints than ``max_joints``, a contact point no joint can move, or closures that do
        not assemble within the joint limits or whose independent joints cannot drive them.
    OutputError
        ``out_dir`` may not be replaced, or the write failed.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import impulsekit as ik
    >>> import impulsekit.modeling
    >>> from impulsekit.modeling.spec import load_spec
    >>> spec = load_spec(Path(impulsekit.modeling.__file__).parent / "specs" / "testbed.toml")
    >>> out = derive(spec, Path(tempfile.mkdtemp()) / "testbed")
    >>> ik.load(out).independent
    ('arm/shoulder', 'arm/elbow', 'arm/wrist')
    """
    t0 = time.perf_counter()
    progress = progress or _quiet
    if inertia_power is not None:
        spec = dataclasses.replace(spec, inertia_power=bool(inertia_power))
    if not armature:
        spec = without_armature(spec)
    check(spec, out_dir, max_joints)
    arm = symbolic(spec, progress)
    log.info("symbolic model of %s: %d definitions in %.2f s", spec.name, len(arm.ladder.defs), time.perf_counter() - t0)
    closed = closure(spec, arm, progress)
    built = functions(spec, arm, closed, progress)
    progress(f"files: {len(built)} functions, the C package and the manifest")
    path = write_model(spec, built, out_dir, closure=closed)
    log.info("wrote %s in %.2f s", path, time.perf_counter() - t0)
    return path
