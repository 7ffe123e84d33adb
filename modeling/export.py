"""Symbolic model -> named casadi functions -> ``generated/<model>/`` (functions + manifest).

The stages run alone: :func:`build_functions` (sympy -> casadi, in memory) and
:func:`write_model` (serialize, hash, manifest; written to a temporary directory and moved
into place whole, so a failure leaves nothing half-written). Output is byte-identical for
the same spec and tool versions.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import sympy as sp
from impulsekit.core.artifact import FORMAT_VERSION, function_file, tool_versions
from impulsekit.modeling.spec import ArmSpec
from impulsekit.modeling.symbolic.closure import ClosureInfo, reduce_sx, validate_closure
from impulsekit.modeling.symbolic.kic import ReducedArm, SymbolicArm
from impulsekit.modeling.translate import Translator

log = logging.getLogger(__name__)

C_DIR = "c"
"""Subdirectory of generated/<model>/ holding the exported C package (impulsekit export-c)."""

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
    "contact_position": "contact point in the base frame",
    "contact_jacobian": "first-order KIC of the contact point G^{v_I}",
    "contact_hessian": "second-order KIC of the contact point H^{v_I}, flattened: column k*n + l holds H_{:kl}",
    "contact_orientation": "planar: absolute angle of the contact link; spatial: its rotation matrix",
    "closure": "loop-closure residual h(phi) and its Jacobian A = dh/dphi (closed chains)",
    "joint_kic": "KICs of all joints w.r.t. the independent ones, G_a^phi and H_aa^phi flattened (closed chains)",
    "body_positions": "each chain's base and every link frame origin, and every link's centre of mass",
}


def build_functions(
    arm: SymbolicArm, progress: Callable[[str], None] | None = None, closure: ClosureInfo | None = None
) -> dict[str, tuple[ca.Function, dict]]:
    """Translate the symbolic model into named casadi functions.

    A serial model's functions take the posture ``q`` (all joints). A closed chain's take
    ``joints`` (every joint, assembled) and return quantities referenced to the independent
    set ``closure.independent`` (the A_p solves inside the graph, :func:`impulsekit.modeling.symbolic.closure.reduce_sx`).
    Returns ``{name: (function, units)}`` where units maps every input and output name to a
    unit string (a list for per-joint units).
    """
    progress = progress or (lambda msg: None)
    spec, N, m = arm.spec, arm.n, arm.m
    closed = bool(spec.closures)
    if closed and closure is None:
        raise ValueError("a closed chain needs its validated ClosureInfo")
    ia = closure.independent if closed else list(range(N))
    types = spec.joint_types
    jl_all = [("rad" if t == "revolute" else "m") for t in types]
    sel = lambda u: [u[i] for i in ia]  # noqa: E731
    jv = sel(["rad/s" if t == "revolute" else "m/s" for t in types])
    ja = sel(["rad/s^2" if t == "revolute" else "m/s^2" for t in types])
    jt = sel(["N m" if t == "revolute" else "N" for t in types])
    na = len(ia)
    posture = "joints" if closed else "q"
    phi = ca.SX.sym(posture, N)
    full = Translator({arm.q[i]: phi[i] for i in range(N)}, arm.ladder.defs)

    progress("reduction to the independent joints" if closed else "translation")
    if closed:
        red = reduce_sx(
            full.matrix(arm.closure_jacobian()), full.matrix(arm.closure_hessian()), full.matrix(arm.inertia_matrix()),
            full.matrix(arm.inertia_power_matrix()), full.matrix(arm.gravity_vector()), full.matrix(arm.contact_jacobian()),
            full.matrix(arm.contact_hessian()), closure.independent, closure.dependent,
        )
        model = ReducedArm(na, m)
        bind: dict = {}
        ph = model.placeholders()
        for j in range(na):
            for k in range(na):
                bind[ph["inertia"][j][k]] = red["inertia"][min(j, k), max(j, k)]
                for l in range(na):
                    bind[ph["inertia_power"][j][k][l]] = red["inertia_power"][j, k * na + l]
            bind[ph["gravity"][j]] = red["gravity"][j]
        for r in range(m):
            for k in range(na):
                bind[ph["jacobian"][r][k]] = red["jacobian"][r, k]
        inertia_out, power_out, grav_out = red["inertia"], red["inertia_power"], red["gravity"]
        jac_out, hess_out = red["jacobian"], red["hessian"]
    else:
        model, bind = arm, {}
    imp = model.impulse_model()
    dyn = model.dynamics_model()

    d = ca.SX.sym("direction", m)
    v = ca.SX.sym("velocity", m)
    vc = ca.SX.sym("object_velocity", m)
    speed = ca.SX.sym("speed")
    e = ca.SX.sym("restitution")
    inv_mc = ca.SX.sym("workpiece_inverse_mass")
    qd = ca.SX.sym("qd", na)
    qdd = ca.SX.sym("qdd", na)
    tau = ca.SX.sym("tau", na)
    inputs = {imp["d"][r]: d[r] for r in range(m)}
    inputs.update({imp["v"][r]: v[r] for r in range(m)})
    inputs.update({imp["vc"][r]: vc[r] for r in range(m)})
    inputs.update({imp["speed"]: speed, imp["restitution"]: e, imp["inv_mc"]: inv_mc})
    inputs.update({dyn["qd"][i]: qd[i] for i in range(na)})
    inputs.update({dyn["qdd"][i]: qdd[i] for i in range(na)})
    inputs.update({dyn["tau"][i]: tau[i] for i in range(na)})
    if closed:
        inputs.update(bind)
        tr = Translator(inputs, model.ladder.defs)
    else:
        full.cache.update(inputs)
        tr = full
        inertia_out, power_out = tr.matrix(arm.inertia_matrix()), tr.matrix(arm.inertia_power_matrix())
        grav_out, jac_out, hess_out = tr.matrix(arm.gravity_vector()), tr.matrix(arm.contact_jacobian()), tr.matrix(arm.contact_hessian())
    col = lambda xs: tr.matrix(sp.Matrix(xs))  # noqa: E731

    mob = tr(imp["mobility"])
    ori_unit = "rad" if spec.planar else "1"
    P = (posture, phi, jl_all)
    impact_in = [P, ("direction", d, "1"), ("velocity", v, "m/s"), ("object_velocity", vc, "m/s"), ("restitution", e, "1"), ("workpiece_inverse_mass", inv_mc, "1/kg")]
    jump = col(imp["velocity_jump"])
    vec_out = [("impulse_vector", col(imp["impulse_vector"]), "N s"), ("velocity_jump", jump, jv)]
    if closed:
        jv_all = ["rad/s" if t == "revolute" else "m/s" for t in types]
        vec_out.append(("joint_velocity_jump", red["G"] @ jump, jv_all))
    table = [
        ("impulse", [P, ("direction", d, "1"), ("speed", speed, "m/s"), ("restitution", e, "1"), ("workpiece_inverse_mass", inv_mc, "1/kg")],
         [("impulse", tr(imp["impulse"]), "N s"), ("mobility", mob, "1/kg")]),
        ("impulse_vector", impact_in, vec_out),
        ("effective_mass", [P, ("direction", d, "1")], [("effective_mass", 1 / mob, "kg"), ("mobility", mob, "1/kg")]),
        ("inertia", [P], [("inertia", inertia_out, "kg m^2 | kg m | kg")]),
        ("inertia_power", [P], [("inertia_power", power_out, "kg m^2 | kg m | kg")]),
        ("gravity", [P], [("gravity", grav_out, jt)]),
        ("inverse_dynamics", [P, ("qd", qd, jv), ("qdd", qdd, ja)], [("tau", col(dyn["torque"]), jt)]),
        ("forward_dynamics", [P, ("qd", qd, jv), ("tau", tau, jt)], [("qdd", col(dyn["acceleration"]), ja)]),
        ("contact_position", [P], [("contact_position", full.matrix(arm.contact_position()), "m")]),
        ("contact_jacobian", [P], [("contact_jacobian", jac_out, "m/rad | 1")]),
        ("contact_hessian", [P], [("contact_hessian", hess_out, "m/rad^2 | 1/rad | 1/m")]),
        ("contact_orientation", [P], [("contact_orientation", full.matrix(arm.contact_orientation()), ori_unit)]),
        ("body_positions", [P], [("frame_origins", full.matrix(arm.frame_origins()), "m"), ("com_positions", full.matrix(arm.com_positions()), "m")]),
    ]
    if closed:
        table += [
            ("closure", [P], [("residual", full.matrix(arm.closure_residual()), "m | rad"), ("jacobian", full.matrix(arm.closure_jacobian()), "m/rad | 1")]),
            ("joint_kic", [P], [("joint_jacobian", red["G"], "1"), ("joint_hessian", red["Hphi"], "1/rad")]),
        ]
    else:
        internal = arm.internal_impulse_model()
        table.append(
            ("internal_impulse", impact_in,
             [("internal_force", tr.matrix(sp.Matrix(internal["force"]).T), "N s"), ("internal_moment", tr.matrix(sp.Matrix(internal["moment"]).T), "N m s")])
        )
    out: dict[str, tuple[ca.Function, dict]] = {}
    for name, ins, outs in table:
        progress(f"casadi function {name}")
        f = ca.Function(
            name,
            [x for _, x, _ in ins],
            [ca.SX(y) if not isinstance(y, ca.SX) else y for _, y, _ in outs],
            [k for k, _, _ in ins],
            [k for k, _, _ in outs],
            {"cse": True},
        )
        units = {k: u for k, _, u in ins}
        units.update({k: u for k, _, u in outs})
        out[name] = (f, units)
    return out


def closure_functions(arm: SymbolicArm) -> tuple[ca.Function, ca.Function]:
    """h(phi) and A(phi) alone, for validating the closure before the full build."""
    phi = ca.SX.sym("joints", arm.n)
    tr = Translator({arm.q[i]: phi[i] for i in range(arm.n)}, arm.ladder.defs)
    h = ca.Function("closure_residual", [phi], [tr.matrix(arm.closure_residual())])
    A = ca.Function("closure_jacobian", [phi], [tr.matrix(arm.closure_jacobian())])
    return h, A


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def write_model(
    spec: ArmSpec, functions: dict[str, tuple[ca.Function, dict]], out_dir: str | Path, closure: ClosureInfo | None = None
) -> Path:
    """Serialize the functions and the manifest into ``out_dir`` (replaced whole, atomically)."""
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", dir=out_dir.parent))
    try:
        entries = {}
        for name in sorted(functions):
            f, units = functions[name]
            data = f.serialize().encode()
            fname = function_file(name)
            (tmp / fname).write_bytes(data)
            entries[name] = {
                "file": fname,
                "sha256": _sha256(data),
                "description": FUNCTION_DOCS.get(name, ""),
                "instructions": int(f.n_instructions()),
                "inputs": [
                    {"name": f.name_in(i), "shape": list(f.size_in(i)), "unit": units[f.name_in(i)]} for i in range(f.n_in())
                ],
                "outputs": [
                    {"name": f.name_out(i), "shape": list(f.size_out(i)), "unit": units[f.name_out(i)]} for i in range(f.n_out())
                ],
            }
        manifest = {
            "format": FORMAT_VERSION,
            "generated_by": "impulsekit derive (generated, do not edit)",
            "model": spec.name,
            "spec_sha256": spec.spec_hash(),
            "spec": spec.to_dict(),
            "tools": tool_versions(),
            "planar": spec.planar,
            "joints": list(spec.joints),
            "independent": [spec.joints[i] for i in closure.independent] if closure else list(spec.joints),
            "closed": closure is not None,
            "closure": None if closure is None else {
                "independent_index": closure.independent,
                "dependent_index": closure.dependent,
                "rows": closure.rows,
                "rank": closure.rank,
                "reference": [float(v) for v in closure.reference],
                "condition_at_reference": closure.condition,
            },
            "joint_types": list(spec.joint_types),
            "limits": [[lo, hi] for lo, hi in spec.limits],
            "links": [f"{c.name}/{lk.name}" for c in spec.chains for lk in c.links],
            "chains": [c.name for c in spec.chains],
            "task_dim": spec.task_dim,
            "functions": entries,
        }
        text = json.dumps(manifest, indent=2, sort_keys=True, allow_nan=True) + "\n"
        (tmp / "manifest.json").write_text(text)
        # the exported C package (DESIGN.md section 5), rendered from the functions just written
        from impulsekit.codegen.cexport import plan_export, render
        from impulsekit.model import Model

        csrc = tmp / C_DIR
        csrc.mkdir()
        sources = {}
        for name, body in sorted(render(plan_export(Model(tmp))).items()):
            (csrc / name).write_text(body)
            sources[f"{C_DIR}/{name}"] = _sha256(body.encode())
        manifest["c_sources"] = sources
        text = json.dumps(manifest, indent=2, sort_keys=True, allow_nan=True) + "\n"
        (tmp / "manifest.json").write_text(text)
        os.chmod(tmp, 0o755)
        if out_dir.exists():
            old = out_dir.with_name(f".{out_dir.name}.old.{os.getpid()}")
            out_dir.rename(old)
            tmp.rename(out_dir)
            shutil.rmtree(old)
        else:
            tmp.rename(out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out_dir


def derive(spec: ArmSpec, out_dir: str | Path, progress: Callable[[str], None] | None = None) -> Path:
    """The whole offline pipeline for a validated spec: symbolic model, functions, files."""
    t0 = time.perf_counter()
    progress = progress or (lambda msg: None)
    arm = SymbolicArm(spec, progress=progress)
    log.info("symbolic model of %s: %d definitions in %.2f s", spec.name, len(arm.ladder.defs), time.perf_counter() - t0)
    closure = None
    if spec.closures:
        progress("assembling the closure, mobility and independent joints")
        closure = validate_closure(spec, *closure_functions(arm))
    functions = build_functions(arm, progress=progress, closure=closure)
    path = write_model(spec, functions, out_dir, closure=closure)
    log.info("wrote %s in %.2f s", path, time.perf_counter() - t0)
    return path
