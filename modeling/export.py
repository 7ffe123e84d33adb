"""Symbolic model -> named casadi functions -> ``generated/<model>/`` (functions, C package, manifest).

The stages run alone: :func:`impulsekit.modeling.functions.build_functions` (sympy -> casadi, in
memory) and :func:`write_model` (serialize, hash, render the C package from the in-memory
artifact, manifest; written to a temporary directory and moved into place whole by
:func:`impulsekit.core.atomic.atomic_directory`, so a failure leaves nothing half-written).
Output is byte-identical for the same spec and tool versions.
"""

from __future__ import annotations

import hashlib
import logging
import time
from collections.abc import Callable
from pathlib import Path

import casadi as ca
from impulsekit.codegen.package import render
from impulsekit.codegen.plan import plan_export
from impulsekit.core.artifact import FORMAT_VERSION, MANIFEST, ModelArtifact, function_file, manifest_text, tool_versions
from impulsekit.core.atomic import atomic_directory
from impulsekit.modeling.functions import FUNCTION_DOCS, build_functions, closure_functions
from impulsekit.modeling.spec import ArmSpec
from impulsekit.modeling.symbolic.closure import ClosureInfo, validate_closure
from impulsekit.modeling.symbolic.kic import SymbolicArm

log = logging.getLogger(__name__)

C_DIR = "c"
"""Subdirectory of generated/<model>/ holding the model's C package (the same files impulsekit export-c writes)."""


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _entry(name: str, f: ca.Function, units: dict, data: bytes) -> dict:
    """The manifest's record of one serialized function: file, hash, description, signature with units."""
    return {
        "file": function_file(name),
        "sha256": _sha256(data),
        "description": FUNCTION_DOCS.get(name, ""),
        "instructions": int(f.n_instructions()),
        "inputs": [{"name": f.name_in(i), "shape": list(f.size_in(i)), "unit": units[f.name_in(i)]} for i in range(f.n_in())],
        "outputs": [{"name": f.name_out(i), "shape": list(f.size_out(i)), "unit": units[f.name_out(i)]} for i in range(f.n_out())],
    }


def _manifest(spec: ArmSpec, entries: dict, closure: ClosureInfo | None) -> dict:
    """Everything ``manifest.json`` says about the model except its C sources."""
    return {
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
        "efforts": list(spec.efforts),
        "velocity_limits": list(spec.velocity_limits),
        "links": [f"{c.name}/{lk.name}" for c in spec.chains for lk in c.links],
        "chains": [c.name for c in spec.chains],
        "task_dim": spec.task_dim,
        "functions": entries,
    }  # fmt: skip


def write_model(
    spec: ArmSpec, functions: dict[str, tuple[ca.Function, dict]], out_dir: str | Path, closure: ClosureInfo | None = None
) -> Path:
    """Serialize the functions, their C package and the manifest into ``out_dir`` (replaced whole, atomically).

    ``manifest.json`` is strict JSON (:func:`impulsekit.core.artifact.manifest_text`).
    """
    out_dir = Path(out_dir)
    with atomic_directory(out_dir) as tmp:
        entries = {}
        for name in sorted(functions):
            f, units = functions[name]
            data = f.serialize().encode()
            (tmp / function_file(name)).write_bytes(data)
            entries[name] = _entry(name, f, units, data)
        manifest = _manifest(spec, entries, closure)
        # the C package (DESIGN.md section 5), rendered from the functions in memory
        artifact = ModelArtifact.from_manifest(manifest, {name: f for name, (f, _) in functions.items()}, source=str(out_dir))
        csrc = tmp / C_DIR
        csrc.mkdir()
        sources = {}
        for name, body in sorted(render(plan_export(artifact, origin="derive")).items()):
            (csrc / name).write_text(body)
            sources[f"{C_DIR}/{name}"] = _sha256(body.encode())
        manifest["c_sources"] = sources
        (tmp / MANIFEST).write_text(manifest_text(manifest))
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
