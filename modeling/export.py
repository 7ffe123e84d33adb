"""Symbolic model -> named casadi functions -> ``generated/<model>/`` (functions, C package, manifest).

The write stage of :mod:`impulsekit.modeling.derive`: :func:`write_model` (serialize, hash,
render the C package from the in-memory artifact, manifest; written to a hidden staging folder and swapped into place by
:func:`impulsekit.core.atomic.atomic_directory`, so a failure or a kill leaves the old model or
the new one, never half of one). Output is byte-identical for the same spec and tool versions.

What derive may replace (:func:`check_model_folder`): a new folder, an empty one, or the folder
of a derived model holding nothing its ``manifest.json`` does not list (the manifest itself, the
``.casadi`` files of ``functions`` and the ``c/`` files of ``c_sources``). Anything else (a
user's files, a folder of models, a model with a file added) is refused and left untouched.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from pathlib import Path

import casadi as ca

from impulsekit.codegen.package import render
from impulsekit.codegen.plan import plan_export
from impulsekit.core.artifact import FORMAT_VERSION, MANIFEST, ModelArtifact, function_file, manifest_text, tool_versions
from impulsekit.core.atomic import atomic_directory, check_destination
from impulsekit.core.errors import OutputError
from impulsekit.modeling.spec import ArmSpec
from impulsekit.modeling.spec import types as spec_types
from impulsekit.modeling.sx.closure import ClosureInfo
from impulsekit.modeling.sx.functions import CLOSED_FUNCTION_DOCS, FUNCTION_DOCS

log = logging.getLogger(__name__)

C_DIR = "c"
"""Subdirectory of generated/<model>/ holding the model's C package (the same files impulsekit export-c writes)."""

def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


SAVE_HEADER = 34
"""Letters of the header (sanity value, protocol, debug flag) that ``Function.serialize`` and ``Function.save`` share."""
SAVE_TAG = b"faeg"
"""The letters ``Function.save`` (casadi 3.8's file serializer) writes after that header and ``serialize`` does not."""
_CHUNK = 1 << 22


def write_function(f: ca.Function, path: Path) -> str:
    """Write ``f.serialize()`` to ``path`` without holding it in memory; return its sha256.

    ``f.serialize()`` returns the whole text record (hundreds of MB for a 60-joint ``inertia_power``)
    and ``.encode()`` copies it again; ``Function.save`` streams the same letters to a file with
    its file tag (:data:`SAVE_TAG`) after the header. The tag is cut out while the file is copied
    in chunks and hashed on the way, so the bytes written are exactly ``f.serialize()``'s; if the
    saved file does not start as expected (another casadi), the record is serialized in memory.

    Parameters
    ----------
    f : casadi.Function
        The function.
    path : pathlib.Path
        The ``.casadi`` file to write (its folder is the staging folder; ``path`` plus ``.save``
        is used on the way and removed).

    Returns
    -------
    str
        The sha256 (hex) of the bytes written.
    """
    raw = path.with_name(path.name + ".save")
    f.save(str(raw))
    digest = hashlib.sha256()
    try:
        with raw.open("rb") as src:
            head = src.read(SAVE_HEADER + len(SAVE_TAG))
            if head[SAVE_HEADER:] != SAVE_TAG:
                data = f.serialize().encode()
                path.write_bytes(data)
                return _sha256(data)
            with path.open("wb") as dst:
                for chunk in (head[:SAVE_HEADER], *iter(lambda: src.read(_CHUNK), b"")):
                    digest.update(chunk)
                    dst.write(chunk)
    finally:
        raw.unlink()
    return digest.hexdigest()


def _entry(name: str, f: ca.Function, units: dict, digest: str, closed: bool = False) -> dict:
    """The manifest's record of one serialized function: file, hash, description, signature with units."""
    return {
        "file": function_file(name),
        "sha256": digest,
        "description": FUNCTION_DOCS.get(name, "") + (CLOSED_FUNCTION_DOCS.get(name, "") if closed else ""),
        "instructions": int(f.n_instructions()),
        **({"form": units["form"]} if "form" in units else {}),  # impulse functions: ldl, articulated_body or articulated_local
        "inputs": [{"name": f.name_in(i), "shape": list(f.size_in(i)), "unit": units[f.name_in(i)]} for i in range(f.n_in())],
        "outputs": [{"name": f.name_out(i), "shape": list(f.size_out(i)), "unit": units[f.name_out(i)]} for i in range(f.n_out())],
    }


def omitted_functions(spec: ArmSpec) -> dict[str, str]:
    """The functions derive leaves out of ``spec``'s model, each with why and how to derive it (the manifest's ``omitted_functions``).

    Parameters
    ----------
    spec : ArmSpec
        The validated spec (its ``inertia_power`` option and joint count).

    Returns
    -------
    dict of str to str
        ``{"inertia_power": reason}`` when P* is not derived (:attr:`ArmSpec.derives_inertia_power`), else empty.
    """
    if spec.derives_inertia_power:
        return {}
    how = "to have it, derive again with --inertia-power (impulsekit derive SPEC_OR_URDF --inertia-power) or with inertia_power = true at the top of a TOML spec"
    if spec.inertia_power is False:
        return {"inertia_power": f"not derived (inertia_power = false: the spec's key or derive --no-inertia-power); {how}"}
    return {"inertia_power": f"not derived: {len(spec.joints)} moving joints, more than {spec_types.INERTIA_POWER_MAX_JOINTS} "
                             f"(derive's default: P* has n^3 entries); {how}"}


def _manifest(spec: ArmSpec, entries: dict, closure: ClosureInfo | None) -> dict:
    """Everything ``manifest.json`` says about the model except its C sources."""
    omitted = omitted_functions(spec)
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
        **({"mimic": [{"joint": j, "follows": m.joint, "multiplier": m.multiplier, "offset": m.offset} for j, m in spec.mimics]}
           if spec.mimics else {}),
        "joint_types": list(spec.joint_types),
        "limits": [[lo, hi] for lo, hi in spec.limits],
        # a number per joint, [lower, upper] where asymmetric (older readers and the bundled models: numbers only)
        "efforts": [hi if lo == -hi else [lo, hi] for lo, hi in spec.effort_bounds],
        "velocity_limits": list(spec.velocity_limits),
        # per joint, only when some joint has one (a model without keeps its bytes): armature is in I*,
        # damping and frictionloss are recorded from the source (MJCF), not part of the impact model
        **{key: [getattr(j, key) for j in spec.joint_specs] for key in ("armature", "damping", "frictionloss")
           if any(getattr(j, key) for j in spec.joint_specs)},
        **({"reader": spec.reader} if spec.reader else {}),  # absent: a TOML spec of inline links
        **({"skipped": list(spec.skipped)} if spec.skipped else {}),
        "links": [f"{c.name}/{lk.name}" for c in spec.chains for lk in c.links],
        "chains": [c.name for c in spec.chains],
        "task_dim": spec.task_dim,
        "functions": entries,
        **({"omitted_functions": omitted} if omitted else {}),  # key absent: nothing left out
        **({"parameters": [{"name": p.name, "value": p.value, "lower": p.lower, "upper": p.upper, "unit": p.unit}
                           for p in spec.parameters if p.base]} if spec.parameters else {}),  # the input p of every function
    }  # fmt: skip


def write_model(
    spec: ArmSpec, functions: dict[str, tuple[ca.Function, dict]], out_dir: str | Path, closure: ClosureInfo | None = None
) -> Path:
    """Serialize the functions, their C package and the manifest into ``out_dir`` (replaced whole, atomically).

    ``manifest.json`` is strict JSON (:func:`impulsekit.core.artifact.manifest_text`).

    Parameters
    ----------
    spec : ArmSpec
        The validated spec the functions were derived from.
    functions : dict of str to tuple of (casadi.Function, dict)
        ``{name: (function, units)}`` (:func:`~impulsekit.modeling.sx.functions.build_functions`).
    out_dir : str or pathlib.Path
        The model folder to write (see :func:`check_model_folder`).
    closure : ClosureInfo, optional
        A closed chain's validated closure (its independent joints and reference posture).

    Returns
    -------
    pathlib.Path
        ``out_dir``.

    Raises
    ------
    OutputError
        ``out_dir`` holds something derive did not make, or the write failed; nothing was changed.
    """
    out_dir = Path(out_dir)
    with atomic_directory(out_dir, check=check_model_folder) as tmp:
        entries = {}
        for name in sorted(functions):
            f, units = functions[name]
            digest = write_function(f, tmp / function_file(name))  # streamed: no copy of the record in memory
            entries[name] = _entry(name, f, units, digest, closure is not None)
        manifest = _manifest(spec, entries, closure)
        # the C package (docs/design.md), rendered from the functions in memory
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


def _unaccounted(out: Path) -> str | None:
    """Why ``out`` (an existing, non-empty folder) is not a derived model's folder; None when it is."""
    try:
        manifest = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return f"it holds {_first(out)} and no {MANIFEST}, so it is not a derived model"
    except (OSError, ValueError) as exc:
        return f"its {MANIFEST} cannot be read as a derived model's ({type(exc).__name__})"
    if not isinstance(manifest, dict) or not str(manifest.get("generated_by", "")).startswith("impulsekit derive"):
        return f"its {MANIFEST} is not one impulsekit derive wrote"
    functions = manifest.get("functions") if isinstance(manifest.get("functions"), dict) else {}
    listed = {MANIFEST} | {str(e.get("file")) for e in functions.values() if isinstance(e, dict)}
    listed |= {str(k) for k in manifest.get("c_sources") or {} if isinstance(k, str)}
    for root, dirs, files in os.walk(out):
        rel = Path(root).relative_to(out)
        for name in sorted(dirs):
            if (out / rel / name).is_symlink() or (rel / name).as_posix() != C_DIR:
                return f"it holds {(rel / name).as_posix()}/, which its {MANIFEST} does not list"
        for name in sorted(files):
            if (rel / name).as_posix() not in listed or (out / rel / name).is_symlink():
                return f"it holds {(rel / name).as_posix()}, which its {MANIFEST} does not list"
    return None


def _first(out: Path) -> str:
    names = sorted(p.name + ("/" if p.is_dir() else "") for p in out.iterdir())
    return ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")


def check_model_folder(out_dir: str | Path) -> Path:
    """Refuse an ``out_dir`` that derive may not replace (see the module docstring).

    Parameters
    ----------
    out_dir : str or pathlib.Path
        The destination folder.

    Returns
    -------
    pathlib.Path
        ``out_dir`` as a path.

    Raises
    ------
    OutputError
        Naming the first file that is in the way; ``out_dir`` is untouched.
    """
    out = check_destination(out_dir)
    if out.is_dir() and any(out.iterdir()):
        why = _unaccounted(out)
        if why:
            raise OutputError(f"{out}: not replaced: {why} (derive replaces only a derived model's folder; choose a new folder)")
    return out
