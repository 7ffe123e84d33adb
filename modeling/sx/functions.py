"""The one table of generated functions: every casadi function a model exports, its inputs, outputs and units.

:func:`function_table` names each function with its inputs and outputs, ``(name, SX, unit)``
each, translated from the symbolic model (sympy -> casadi, :class:`impulsekit.modeling.sx.translate.Translator`);
:func:`build_functions` turns the table into named casadi functions. A serial model's functions
take the posture ``q`` (all joints); a closed chain's take ``joints`` (every joint, assembled)
and return quantities referenced to the independent set (:mod:`impulsekit.modeling.sx.reduction`).
Units: a string, or a list of strings (one per joint); "a | b | c" gives the unit by joint type.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import sympy as sp

from impulsekit.core.casadi_record import FUNCTION_OPTIONS
from impulsekit.core.errors import Problem, SpecError
from impulsekit.modeling.sx.articulated_world import choose_forms
from impulsekit.modeling.sx.closure import ClosureInfo
from impulsekit.modeling.sx.inertia_power import inertia_power_sx, translate_terms, velocity_terms_sx
from impulsekit.modeling.sx.reduction import reduce_to_independent
from impulsekit.modeling.sx.translate import Translator
from impulsekit.modeling.symbolic.kic import SymbolicArm
from impulsekit.modeling.symbolic.parameters import defaults as parameter_defaults
from impulsekit.modeling.symbolic.parameters import symbols as parameter_symbols

FUNCTION_DOCS = {
    "impulse": "impulse measure F_imp, eq. (19) with the (1+e) of eq. (12), N s; and the arm's inverse effective mass along n",
    "impulse_vector": "external impulse F~_I on the arm at the contact, eq. (12), N s (the workpiece receives -F~_I); joint velocity jump, eq. (6)",
    "internal_impulse": "impulsive reactions carried by each joint (column k: joint k), force and moment about the carried link's origin, exerted on the outboard links",
    "effective_mass": "the arm's effective mass along n, 1 / (n^T G I*^-1 G^T n), kg, and its inverse",
    "inertia": "inertia matrix I* referenced to the independent joints",
    "inertia_power": "inertia power array P*, flattened: entry (j, k*n + l) = P*_jkl",
    "gravity": "joint load holding the arm against gravity, -sum_i m_i G^{c_i T} g",
    "inverse_dynamics": "T = I* phi'' + phi'^T P* phi' + gravity",
    "forward_dynamics": "phi'' = I*^-1 (T - phi'^T P* phi' - gravity)",
    "cutting_dynamics": "T = I* phi'' + phi'^T P* phi' + gravity + G^T (F_c n): the torque with the workpiece pushing back with F_c along -n",
    "contact_velocity": "contact point velocity G phi' and the drift of its acceleration phi'^T H phi' (x'' = G phi'' + drift)",
    "contact_position": "contact point in the base frame",
    "contact_jacobian": "first-order KIC of the contact point G^{v_I}",
    "contact_hessian": "second-order KIC of the contact point H^{v_I}, flattened: column k*n + l holds H_{:kl}",
    "contact_orientation": "planar: absolute angle of the contact link; spatial: its rotation matrix",
    "closure": "loop-closure residual h(phi) and its Jacobian A = dh/dphi (closed chains)",
    "joint_kic": "KICs of all joints w.r.t. the independent ones, G_a^phi and H_aa^phi flattened (closed chains)",
    "body_positions": "each chain's base and every link frame origin, and every link's centre of mass",
}


CLOSED_FUNCTION_DOCS = {
    "internal_impulse": "; and closure_impulse, the impact solve's multipliers, one per closure row: the impulse on the closure's frame a "
                        "(frame b receives the opposite), N s or N m s, world axes; a mimic joint's row: the coupling's impulse at that joint",
}
"""What a closed chain's (or a model with mimic joints') function adds to its :data:`FUNCTION_DOCS` entry."""


@dataclass
class _Quantities:
    """The translated quantities the table draws on (one derivation, serial or closed)."""

    tr: Translator  # the impulse and dynamics formulas, inputs bound
    full: Translator  # full-coordinate quantities of every joint
    imp: dict
    dyn: dict
    sym: dict[str, ca.SX]  # the functions' inputs
    out: dict[str, ca.SX]  # inertia, inertia_power, gravity, jacobian, hessian (independent joints)
    units: dict[str, object]
    reduced: dict = field(default_factory=dict)  # a closed chain's reduce_sx quantities (G, Hphi, ...)


def _joint_units(types: tuple[str, ...], ia: list[int]) -> dict[str, object]:
    rev = lambda a, b: [a if t == "revolute" else b for t in types]  # noqa: E731
    sel = lambda u: [u[i] for i in ia]  # noqa: E731
    return {
        "position": rev("rad", "m"), "velocity_all": rev("rad/s", "m/s"), "velocity": sel(rev("rad/s", "m/s")),
        "acceleration": sel(rev("rad/s^2", "m/s^2")), "load": sel(rev("N m", "N")),
    }  # fmt: skip


def _quantities(arm: SymbolicArm, closure: ClosureInfo | None, progress: Callable[[str], None], power: bool = True) -> _Quantities:
    """Translate the model: the posture symbol, the reduction of a closed chain, the inputs bound (P* when ``power``)."""
    spec, N, m = arm.spec, arm.n, arm.m
    closed = spec.constrained  # loop closures or mimic joints
    ia = closure.independent if closed else list(range(N))
    na = len(ia)
    posture = "joints" if closed else "q"
    phi = ca.SX.sym(posture, N)
    psyms = parameter_symbols(spec)  # a spec with parameters: every function takes them as the input p
    pvec = ca.SX.sym("p", len(psyms)) if psyms else None
    bound = {s: pvec[k] for k, s in enumerate(psyms)}
    full = Translator({**{arm.q[i]: phi[i] for i in range(N)}, **bound}, arm.ladder.defs)
    progress("reduction to the independent joints" if closed else "translation")
    qd, qdd, tau = ca.SX.sym("qd", na), ca.SX.sym("qdd", na), ca.SX.sym("tau", na)
    red = reduce_to_independent(arm, full, closure, qd) if closed else None
    model = red.model if closed else arm
    imp = model.impulse_model()
    dyn = model.dynamics_model()
    d, v, vc = ca.SX.sym("direction", m), ca.SX.sym("velocity", m), ca.SX.sym("object_velocity", m)
    speed, e, inv_mc = ca.SX.sym("speed"), ca.SX.sym("restitution"), ca.SX.sym("workpiece_inverse_mass")
    sym = {"posture": phi, "direction": d, "velocity": v, "object_velocity": vc, "speed": speed, "restitution": e,
           "workpiece_inverse_mass": inv_mc, "qd": qd, "qdd": qdd, "tau": tau, "cutting_force": ca.SX.sym("cutting_force")}  # fmt: skip
    if psyms:
        sym["p"] = pvec
    inputs = dict(bound)
    inputs.update({imp["d"][r]: d[r] for r in range(m)})
    inputs.update({imp["v"][r]: v[r] for r in range(m)})
    inputs.update({imp["vc"][r]: vc[r] for r in range(m)})
    inputs.update({imp["speed"]: speed, imp["restitution"]: e, imp["inv_mc"]: inv_mc})
    inputs.update({dyn["qd"][i]: qd[i] for i in range(na)})
    inputs.update({dyn["qdd"][i]: qdd[i] for i in range(na)})
    inputs.update({dyn["tau"][i]: tau[i] for i in range(na)})
    if closed:
        inputs.update(red.bind)
        tr = Translator(inputs, red.model.ladder.defs)
        q = red.quantities
        out = {"inertia": q["inertia"], "inertia_power": q["inertia_power"], "gravity": q["gravity"], "jacobian": q["jacobian"], "hessian": q["hessian"]}
    else:
        bodies, axes = translate_terms(arm, full)  # P* and phi'^T P* phi' in casadi, from the body KICs
        velocity = velocity_terms_sx(bodies, axes, qd)
        inputs.update({dyn["velocity_terms"][j]: velocity[j] for j in range(na)})
        full.cache.update(inputs)
        tr = full
        out = {"inertia": tr.matrix(arm.inertia_matrix()), "inertia_power": inertia_power_sx(bodies, axes) if power else None}
        out.update(gravity=tr.matrix(arm.gravity_vector()), jacobian=tr.matrix(arm.contact_jacobian()), hessian=tr.matrix(arm.contact_hessian()))
    units = _joint_units(spec.joint_types, ia)
    units["posture_name"] = posture
    return _Quantities(tr, full, imp, dyn, sym, out, units, red.quantities if closed else {})


def _closed_internal(arm: SymbolicArm, Q: _Quantities, closure: ClosureInfo, jump: ca.SX, F: ca.SX) -> list:
    """A closed chain's internal impulses: the joints' reactions and the closure impulses, from the impact solve's multipliers.

    The impact solve ``[M A^T; A 0] [dphi'; -Lambda] = [J^T F~_I; 0]`` over every joint gives
    ``A^T Lambda = M dphi' - J^T F~_I``; its dependent columns, ``A_p^T Lambda = (M dphi' - J^T F~_I)_p``,
    give Lambda exactly (A_p is regular). Lambda is the impulse on each closure's frame a (frame b
    receives -Lambda); a mimic row's is the coupling's impulse, acting at the mimic joint (and,
    times -multiplier, at the joint it follows).
    """
    full, ip = Q.full, closure.dependent
    M, A, J = full.matrix(arm.inertia_matrix()), full.matrix(arm.closure_jacobian()), full.matrix(arm.contact_jacobian())
    lam = ca.solve(A[:, ip].T, (M @ jump - J.T @ F)[ip])
    ph_jump = [sp.Symbol(f"jump_all_{k}", real=True) for k in range(arm.n)]
    ph_F = [sp.Symbol(f"F_all_{r}", real=True) for r in range(arm.m)]
    ph_lam = [sp.Symbol(f"Lambda_{i}", real=True) for i in range(A.shape[0])]
    full.cache.update({s: jump[k] for k, s in enumerate(ph_jump)})
    full.cache.update({s: F[r] for r, s in enumerate(ph_F)})
    full.cache.update({s: lam[i] for i, s in enumerate(ph_lam)})
    internal = arm.internal_impulse_model(ph_jump, ph_F, ph_lam)
    types = dict(zip(arm.spec.joints, arm.spec.joint_types))
    units = ["N s" if " position " in lb else "N m s" if " orientation " in lb else
             ("N m s" if types[lb.split(" ", 1)[1]] == "revolute" else "N s") for lb in arm.closure_labels]
    return [("internal_force", full.matrix(sp.Matrix(internal["force"]).T), "N s"),
            ("internal_moment", full.matrix(sp.Matrix(internal["moment"]).T), "N m s"),
            ("closure_impulse", lam, units)]


def function_table(
    arm: SymbolicArm, closure: ClosureInfo | None = None, progress: Callable[[str], None] | None = None, inertia_power: bool = True
) -> list:
    """Every generated function: ``[(name, [(input, SX, unit), ...], [(output, SX, unit), ...]), ...]``.

    Parameters
    ----------
    arm : SymbolicArm
        The symbolic model.
    closure : ClosureInfo, optional
        A closed chain's validated closure (required when the spec has closures).
    progress : callable, optional
        ``progress(message)``, called with a line per stage.
    inertia_power : bool, default True
        Include the ``inertia_power`` function (P*, n x n^2 outputs; False leaves it out and, for
        a serial arm, does not build it).

    Returns
    -------
    list of tuple
        ``(name, inputs, outputs)``, each input and output a ``(name, casadi.SX, unit)``; a unit
        is a string, or a list of strings (one per joint). The impulse rows carry a fourth
        element, their form (:func:`impulsekit.modeling.sx.articulated_world.choose_forms`).

    Raises
    ------
    ValueError
        A closed chain without its ``closure``.
    """
    progress = progress or (lambda msg: None)
    closed = arm.spec.constrained
    if closed and closure is None:
        raise ValueError("a closed chain needs its validated ClosureInfo")
    Q = _quantities(arm, closure, progress, inertia_power)
    tr, full, imp, dyn, s, o, u = Q.tr, Q.full, Q.imp, Q.dyn, Q.sym, Q.out, Q.units
    col = lambda xs: tr.matrix(sp.Matrix(xs))  # noqa: E731
    jv, ja, jt = u["velocity"], u["acceleration"], u["load"]
    mob = tr(imp["mobility"])
    if not isinstance(mob, ca.SX) and float(mob) == 0.0:  # sympy folded it to 0: 1 / mob would be a ZeroDivisionError
        raise SpecError([Problem(arm.spec.source, "contact", "a contact point the joints can move (its KIC G^{v_I} not identically zero)",
                                 "a contact Jacobian identically zero (the point lies on the axis of every joint)")])
    P = (u["posture_name"], s["posture"], u["position"])
    n, e, inv_mc = ("direction", s["direction"], "1"), ("restitution", s["restitution"], "1"), ("workpiece_inverse_mass", s["workpiece_inverse_mass"], "1/kg")
    impact_in = [P, n, ("velocity", s["velocity"], "m/s"), ("object_velocity", s["object_velocity"], "m/s"), e, inv_mc]
    jump = col(imp["velocity_jump"])
    vec_out = [("impulse_vector", col(imp["impulse_vector"]), "N s"), ("velocity_jump", jump, jv)]
    if closed:
        vec_out.append(("joint_velocity_jump", Q.reduced["G"] @ jump, u["velocity_all"]))
    table = [
        ("impulse", [P, n, ("speed", s["speed"], "m/s"), e, inv_mc], [("impulse", tr(imp["impulse"]), "N s"), ("mobility", mob, "1/kg")]),
        ("impulse_vector", impact_in, vec_out),
        ("effective_mass", [P, n], [("effective_mass", 1 / mob, "kg"), ("mobility", mob, "1/kg")]),
        ("inertia", [P], [("inertia", o["inertia"], "kg m^2 | kg m | kg")]),
        ("inertia_power", [P], [("inertia_power", o["inertia_power"], "kg m^2 | kg m | kg")]),
        ("gravity", [P], [("gravity", o["gravity"], jt)]),
        ("inverse_dynamics", [P, ("qd", s["qd"], jv), ("qdd", s["qdd"], ja)], [("tau", col(dyn["torque"]), jt)]),
        ("forward_dynamics", [P, ("qd", s["qd"], jv), ("tau", s["tau"], jt)], [("qdd", col(dyn["acceleration"]), ja)]),
        ("cutting_dynamics", [P, ("qd", s["qd"], jv), ("qdd", s["qdd"], ja), n, ("cutting_force", s["cutting_force"], "N")],
         [("tau", col(dyn["torque"]) + o["jacobian"].T @ (s["cutting_force"] * s["direction"]), jt)]),
        ("contact_velocity", [P, ("qd", s["qd"], jv)],
         [("contact_velocity", o["jacobian"] @ s["qd"], "m/s"), ("drift", o["hessian"] @ ca.kron(s["qd"], s["qd"]), "m/s^2")]),
        ("contact_position", [P], [("contact_position", full.matrix(arm.contact_position()), "m")]),
        ("contact_jacobian", [P], [("contact_jacobian", o["jacobian"], "m/rad | 1")]),
        ("contact_hessian", [P], [("contact_hessian", o["hessian"], "m/rad^2 | 1/rad | 1/m")]),
        ("contact_orientation", [P], [("contact_orientation", full.matrix(arm.contact_orientation()), "rad" if arm.spec.planar else "1")]),
        ("body_positions", [P], [("frame_origins", full.matrix(arm.frame_origins()), "m"), ("com_positions", full.matrix(arm.com_positions()), "m")]),
    ]
    if not inertia_power:
        table = [row for row in table if row[0] != "inertia_power"]
    parametric = "p" in s
    if closed:
        table += [
            ("closure", [P], [("residual", full.matrix(arm.closure_residual()), "m | rad"), ("jacobian", full.matrix(arm.closure_jacobian()), "m/rad | 1")]),
            ("joint_kic", [P], [("joint_jacobian", Q.reduced["G"], "1"), ("joint_hessian", Q.reduced["Hphi"], "1/rad")]),
            ("internal_impulse", impact_in, _closed_internal(arm, Q, closure, Q.reduced["G"] @ jump, col(imp["impulse_vector"]))),
        ]
    else:
        internal = arm.internal_impulse_model()
        table.append(
            ("internal_impulse", impact_in,
             [("internal_force", tr.matrix(sp.Matrix(internal["force"]).T), "N s"), ("internal_moment", tr.matrix(sp.Matrix(internal["moment"]).T), "N m s")])
        )  # fmt: skip
    if parametric:  # the parameters, last input of every function
        punits = [p.unit or "1" for p in arm.spec.parameters if p.base]
        table = [(name, ins + [("p", s["p"], punits)], outs, *rest) for name, ins, outs, *rest in table]
    # impulse, impulse_vector, effective_mass: the LDL^T or the articulated-body form, whichever is cheaper
    # (the articulated-body forms read the spec's numbers in floats: a parametric model keeps LDL^T)
    serial = not closed and not parametric
    return choose_forms(arm if serial else None, tr if serial else None, s, table)


def build_functions(
    arm: SymbolicArm, progress: Callable[[str], None] | None = None, closure: ClosureInfo | None = None, inertia_power: bool = True
) -> dict[str, tuple[ca.Function, dict]]:
    """Translate the symbolic model into named casadi functions (:func:`function_table`).

    Parameters
    ----------
    arm : SymbolicArm
        The symbolic model.
    progress : callable, optional
        ``progress(message)``, called once per function.
    closure : ClosureInfo, optional
        A closed chain's validated closure.
    inertia_power : bool, default True
        Build the ``inertia_power`` function (:func:`function_table`).

    Returns
    -------
    dict of str to tuple of (casadi.Function, dict)
        ``{name: (function, units)}`` where units maps every input and output name to a unit
        string (a list for per-joint units), and for the impulse functions ``form`` to their form.
    """
    progress = progress or (lambda msg: None)
    table = function_table(arm, closure, progress, inertia_power)
    # Common subexpressions are eliminated once over every output (one casadi Function with cse,
    # called on its own inputs: the same instructions as each function's own cse, at a tenth of the cost).
    progress("common subexpressions of all functions")
    inputs = list({k: x for _, ins, *_ in table for k, x, _ in ins}.items())
    shared = ca.Function("shared", [x for _, x in inputs], [ca.SX(y) if not isinstance(y, ca.SX) else y for _, _, outs, *_ in table for _, y, _ in outs],
                         {"cse": True})  # fmt: skip
    # a row may carry the impulse functions' chosen form (modeling.sx.articulated_world.choose_forms)
    layout = [(name, ins, [(k, u) for k, _, u in outs], form) for name, ins, outs, *form in table]
    del table  # the un-shared expression graph is freed before the shared one is built (peak memory)
    values = iter(shared.call([x for _, x in inputs]))
    del shared
    out: dict[str, tuple[ca.Function, dict]] = {}
    for name, ins, outs, form in layout:
        progress(f"casadi function {name}")
        # built with the options the loader rebuilds a record with (casadi_record.read_function checks the
        # round trip byte for byte): the shared pass leaves each function's own cse little to do, but an
        # output subset of the shared graph is not always in the order cse gives it (a mimic gripper's dynamics)
        f = ca.Function(name, [x for _, x, _ in ins], [next(values) for _ in outs], [k for k, _, _ in ins], [k for k, _ in outs], FUNCTION_OPTIONS)
        units = {k: u for k, _, u in ins}
        units.update(dict(outs))
        if form:
            units["form"] = form[0]  # recorded in the manifest's entry
        out[name] = (f, units)
    return out


def closure_functions(arm: SymbolicArm) -> tuple[ca.Function, ca.Function]:
    """h(phi) and A(phi) alone, for validating the closure before the full build.

    Parameters
    ----------
    arm : SymbolicArm
        The symbolic model of a closed chain.

    Returns
    -------
    residual : casadi.Function
        ``closure_residual(joints)``: the closure residual h(phi), m and rad.
    jacobian : casadi.Function
        ``closure_jacobian(joints)``: A = dh/dphi.
    """
    phi = ca.SX.sym("joints", arm.n)
    # parameters at their defaults: the closure is validated (and its reference posture solved) there
    tr = Translator({**{arm.q[i]: phi[i] for i in range(arm.n)}, **parameter_defaults(arm.spec)}, arm.ladder.defs)
    h = ca.Function("closure_residual", [phi], [tr.matrix(arm.closure_residual())])
    A = ca.Function("closure_jacobian", [phi], [tr.matrix(arm.closure_jacobian())])
    return h, A
