"""The combined controller step: one casadi function of a control cycle's quantities (``export-c --step``).

A computed-torque loop calls, every cycle, the torque with the cutting load (``cutting_dynamics``),
the contact's position (``contact_position``), its velocity and drift (``contact_velocity``), and
may watch the impulse and effective mass at the current state (``impulse``). Called one by one,
each recomputes the kinematics and every sine and cosine. :func:`step_function` calls the model's
own functions on one set of symbols and builds a single SX function with common subexpressions
eliminated (casadi's ``cse``), so they are computed once. No formula is written here: every
output is a generated function's output; the only composition is the impulse's speed, the contact
velocity's component along n, ``max(n . v / |n|, 0)`` (no impact while the contact moves away).
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca

from impulsekit.codegen.plan import STEP
from impulsekit.core.artifact import ModelArtifact
from impulsekit.core.errors import ExportError

PARTS = ("cutting_dynamics", "contact_position", "contact_velocity", "impulse")
"""The generated functions the step combines, in the order of its outputs."""

DESCRIPTION = (
    "one control step: the torque for a desired acceleration with the cutting load (cutting_dynamics), the contact "
    "position, its velocity and drift q'^T H q' (contact_velocity), and the impulse F_imp and the arm's mobility "
    "n^T G I*^-1 G^T n at the current state, with the speed max(n . v / |n|, 0) of the contact along n; one "
    "evaluation, common subexpressions shared"
)


def step_function(art: ModelArtifact) -> ca.Function:
    """The step of ``art`` as one SX function, inputs by name in the parts' order, outputs the parts' outputs.

    Parameters
    ----------
    art : ModelArtifact
        The model; it must have every function of :data:`PARTS`.

    Returns
    -------
    casadi.Function
        ``step``: inputs the union of the parts' inputs (``speed`` excepted: derived), outputs every
        part's outputs (``mobility`` once), built with ``cse``.

    Raises
    ------
    ExportError
        A part is missing, or two parts name one input with different shapes.
    """
    missing = [n for n in PARTS if n not in art.functions]
    if missing:
        raise ExportError(f"--step: the model {art.name} has no {', '.join(missing)} (the step combines {', '.join(PARTS)})")
    symbols: dict[str, ca.SX] = {}
    for name in PARTS:
        f = art.functions[name]
        for k in range(f.n_in()):
            arg, shape = f.name_in(k), f.size_in(k)
            if arg == "speed":
                continue
            if arg in symbols and symbols[arg].shape != shape:
                raise ExportError(f"--step: input {arg} is {symbols[arg].shape} in one part and {shape} in {name}")
            symbols.setdefault(arg, ca.SX.sym(arg, *shape))
    outputs: dict[str, ca.SX] = {}
    for name in PARTS:
        f = art.functions[name]
        args = {a: symbols[a] for a in (f.name_in(k) for k in range(f.n_in())) if a != "speed"}
        if name == "impulse":
            n = symbols["direction"]
            v = outputs["contact_velocity"]
            args["speed"] = ca.fmax(ca.dot(n, v) / ca.norm_2(n), 0)
        for out, value in f.call(args).items():
            outputs.setdefault(out, ca.densify(value))
    ins, outs = list(symbols), list(outputs)
    return ca.Function(STEP, [symbols[a] for a in ins], [outputs[o] for o in outs], ins, outs, {"cse": True})


def with_step(art: ModelArtifact) -> ModelArtifact:
    """``art`` with the step added to its functions (its units taken from the parts).

    Parameters
    ----------
    art : ModelArtifact
        The model.

    Returns
    -------
    ModelArtifact
        A copy with ``functions["step"]``, its description and units.

    Raises
    ------
    ExportError
        The model already has a function named ``step``, or lacks a part (:func:`step_function`).
    """
    if STEP in art.functions:
        raise ExportError(f"--step: the model {art.name} already has a function named {STEP}")
    f = step_function(art)
    parts = sum(int(art.functions[n].n_instructions()) for n in PARTS)
    cost = f"; {int(f.n_instructions())} casadi instructions against {parts} for {', '.join(PARTS)} called one by one"
    units: dict[str, object] = {}
    for name in PARTS:
        units.update({k: v for k, v in art.units.get(name, {}).items() if k not in units})
    return replace(
        art,
        functions={**art.functions, STEP: f},
        descriptions={**art.descriptions, STEP: DESCRIPTION + cost},
        units={**art.units, STEP: units},
    )
