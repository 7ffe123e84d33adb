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

from modeling.kic import SymbolicArm
from modeling.spec import ArmSpec
from modeling.translate import Translator
from runtime.manifest import FORMAT_VERSION, function_file, tool_versions

log = logging.getLogger(__name__)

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
    "body_positions": "each chain's base and every link frame origin, and every link's centre of mass",
}


def build_functions(arm: SymbolicArm, progress: Callable[[str], None] | None = None) -> dict[str, tuple[ca.Function, dict]]:
    """Translate the symbolic model into named casadi functions.

    Returns ``{name: (function, units)}`` where units maps every input and output name to
    a unit string (a list for per-joint units).
    """
    progress = progress or (lambda msg: None)
    spec, n, m = arm.spec, arm.n, arm.m
    jl = ["rad" if t == "revolute" else "m" for t in spec.joint_types]
    jv = ["rad/s" if t == "revolute" else "m/s" for t in spec.joint_types]
    ja = ["rad/s^2" if t == "revolute" else "m/s^2" for t in spec.joint_types]
    jt = ["N m" if t == "revolute" else "N" for t in spec.joint_types]
    imp = arm.impulse_model()
    dyn = arm.dynamics_model()
    internal = arm.internal_impulse_model()

    q = ca.SX.sym("q", n)
    d = ca.SX.sym("direction", m)
    v = ca.SX.sym("velocity", m)
    vc = ca.SX.sym("object_velocity", m)
    speed = ca.SX.sym("speed")
    e = ca.SX.sym("restitution")
    inv_mc = ca.SX.sym("workpiece_inverse_mass")
    qd = ca.SX.sym("qd", n)
    qdd = ca.SX.sym("qdd", n)
    tau = ca.SX.sym("tau", n)
    inputs = {arm.q[i]: q[i] for i in range(n)}
    inputs.update({imp["d"][r]: d[r] for r in range(m)})
    inputs.update({imp["v"][r]: v[r] for r in range(m)})
    inputs.update({imp["vc"][r]: vc[r] for r in range(m)})
    inputs.update({imp["speed"]: speed, imp["restitution"]: e, imp["inv_mc"]: inv_mc})
    inputs.update({dyn["qd"][i]: qd[i] for i in range(n)})
    inputs.update({dyn["qdd"][i]: qdd[i] for i in range(n)})
    inputs.update({dyn["tau"][i]: tau[i] for i in range(n)})
    tr = Translator(inputs, arm.ladder.defs)
    col = lambda xs: tr.matrix(sp.Matrix(xs))  # noqa: E731

    mob = tr(imp["mobility"])
    ori_unit = "rad" if spec.planar else "1"
    table = [
        ("impulse", [("q", q, jl), ("direction", d, "1"), ("speed", speed, "m/s"), ("restitution", e, "1"), ("workpiece_inverse_mass", inv_mc, "1/kg")],
         [("impulse", tr(imp["impulse"]), "N s"), ("mobility", mob, "1/kg")]),
        ("impulse_vector", [("q", q, jl), ("direction", d, "1"), ("velocity", v, "m/s"), ("object_velocity", vc, "m/s"), ("restitution", e, "1"), ("workpiece_inverse_mass", inv_mc, "1/kg")],
         [("impulse_vector", col(imp["impulse_vector"]), "N s"), ("velocity_jump", col(imp["velocity_jump"]), jv)]),
        ("internal_impulse", [("q", q, jl), ("direction", d, "1"), ("velocity", v, "m/s"), ("object_velocity", vc, "m/s"), ("restitution", e, "1"), ("workpiece_inverse_mass", inv_mc, "1/kg")],
         [("internal_force", tr.matrix(sp.Matrix(internal["force"]).T), "N s"), ("internal_moment", tr.matrix(sp.Matrix(internal["moment"]).T), "N m s")]),
        ("effective_mass", [("q", q, jl), ("direction", d, "1")],
         [("effective_mass", 1 / mob, "kg"), ("mobility", mob, "1/kg")]),
        ("inertia", [("q", q, jl)], [("inertia", tr.matrix(arm.inertia_matrix()), "kg m^2 | kg m | kg")]),
        ("inertia_power", [("q", q, jl)], [("inertia_power", tr.matrix(arm.inertia_power_matrix()), "kg m^2 | kg m | kg")]),
        ("gravity", [("q", q, jl)], [("gravity", col(arm.gravity), jt)]),
        ("inverse_dynamics", [("q", q, jl), ("qd", qd, jv), ("qdd", qdd, ja)], [("tau", col(dyn["torque"]), jt)]),
        ("forward_dynamics", [("q", q, jl), ("qd", qd, jv), ("tau", tau, jt)], [("qdd", col(dyn["acceleration"]), ja)]),
        ("contact_position", [("q", q, jl)], [("contact_position", tr.matrix(arm.contact_position()), "m")]),
        ("contact_jacobian", [("q", q, jl)], [("contact_jacobian", tr.matrix(arm.contact_jacobian()), "m/rad | 1")]),
        ("contact_hessian", [("q", q, jl)], [("contact_hessian", tr.matrix(arm.contact_hessian()), "m/rad^2 | 1/rad | 1/m")]),
        ("contact_orientation", [("q", q, jl)], [("contact_orientation", tr.matrix(arm.contact_orientation()), ori_unit)]),
        ("body_positions", [("q", q, jl)], [("frame_origins", tr.matrix(arm.frame_origins()), "m"), ("com_positions", tr.matrix(arm.com_positions()), "m")]),
    ]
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


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def write_model(spec: ArmSpec, functions: dict[str, tuple[ca.Function, dict]], out_dir: str | Path) -> Path:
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
            "independent": list(spec.independent),
            "joint_types": list(spec.joint_types),
            "limits": [[lo, hi] for lo, hi in spec.limits],
            "links": [f"{c.name}/{lk.name}" for c in spec.chains for lk in c.links],
            "chains": [c.name for c in spec.chains],
            "task_dim": spec.task_dim,
            "functions": entries,
        }
        text = json.dumps(manifest, indent=2, sort_keys=True, allow_nan=True) + "\n"
        (tmp / "manifest.json").write_text(text)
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
    functions = build_functions(arm, progress=progress)
    path = write_model(spec, functions, out_dir)
    log.info("wrote %s in %.2f s", path, time.perf_counter() - t0)
    return path
