"""The manifest of a generated model directory: format, tool versions, verification."""

from __future__ import annotations

import hashlib
import json
from importlib import metadata
from pathlib import Path

from impulsekit.core.errors import ArtifactError

FORMAT_VERSION = 1
MANIFEST = "manifest.json"


def function_file(name: str) -> str:
    return f"{name}.casadi"


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "unknown"


def tool_versions() -> dict[str, str]:
    """Versions of the tools the artifacts depend on (casadi's serialization format, sympy's ordering)."""
    return {"impulsekit": _version("impulsekit"), "casadi": _version("casadi"), "sympy": _version("sympy")}


def read_manifest(directory: Path) -> dict:
    """Read ``manifest.json`` and check every listed file against its sha256."""
    path = directory / MANIFEST
    if not path.is_file():
        raise ArtifactError(f"{directory}: no {MANIFEST}; not a generated model directory (run impulsekit derive SPEC)")
    try:
        manifest = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ArtifactError(f"{path}: not valid JSON ({exc})") from None
    if manifest.get("format") != FORMAT_VERSION:
        raise ArtifactError(f"{path}: format: expected {FORMAT_VERSION}, got {manifest.get('format')!r}")
    for key in ("model", "spec_sha256", "joints", "functions", "task_dim", "planar"):
        if key not in manifest:
            raise ArtifactError(f"{path}: {key}: expected a value, got nothing")
    for name, entry in manifest["functions"].items():
        fpath = directory / entry["file"]
        if not fpath.is_file():
            raise ArtifactError(f"{path}: functions.{name}: expected file {entry['file']}, got no such file")
        digest = hashlib.sha256(fpath.read_bytes()).hexdigest()
        if digest != entry["sha256"]:
            raise ArtifactError(
                f"{fpath}: sha256: expected {entry['sha256'][:16]}... from the manifest, got {digest[:16]}... "
                "(the file was changed after generation; regenerate with impulsekit derive)"
            )
    for rel, digest in manifest.get("c_sources", {}).items():
        fpath = directory / rel
        if not fpath.is_file():
            raise ArtifactError(f"{path}: c_sources.{rel}: expected the exported C file, got no such file")
        if hashlib.sha256(fpath.read_bytes()).hexdigest() != digest:
            raise ArtifactError(f"{fpath}: sha256: expected {digest[:16]}... from the manifest, got another (the file was changed after generation)")
    return manifest
