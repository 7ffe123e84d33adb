"""A generated model: its manifest (format, tool versions, strict JSON, verification) and its in-memory artifact.

:class:`ModelArtifact` is what the C code generator works from: the model's name, its casadi
functions and the manifest facts the C package needs. ``impulsekit derive`` builds it from the
functions it has just made; the evaluation side builds it from a loaded model or from a model
folder (:func:`load_artifact`).
"""

from __future__ import annotations

import hashlib
import json
import math
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import casadi as ca

from impulsekit.core.casadi_record import read_function, read_header
from impulsekit.core.errors import ArtifactError
from impulsekit.core.jsonout import json_safe
from impulsekit.core.manifest_schema import check_manifest

FORMAT_VERSION = 1
MANIFEST = "manifest.json"


def function_file(name: str) -> str:
    """The file name of a generated function in a model folder.

    Parameters
    ----------
    name : str
        The function's name (e.g. ``impulse``).

    Returns
    -------
    str
        ``"{name}.casadi"``.
    """
    return f"{name}.casadi"


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "unknown"


def tool_versions() -> dict[str, str]:
    """Versions of the tools the artifacts depend on (casadi's serialization format, sympy's ordering).

    Returns
    -------
    dict of str to str
        ``{"impulsekit": ..., "casadi": ..., "sympy": ...}``; ``"unknown"`` for a tool not installed.
    """
    return {"impulsekit": _version("impulsekit"), "casadi": _version("casadi"), "sympy": _version("sympy")}


def manifest_text(manifest: dict) -> str:
    """``manifest.json``'s text: strict JSON, keys sorted, non-finite floats as ``"inf"``/``"-inf"``/``"nan"``.

    An unlimited joint limit is written as the string ``"inf"`` (or ``"-inf"``), the convention of
    :mod:`impulsekit.core.jsonout`; :func:`read_manifest` reads it back as a float.

    Parameters
    ----------
    manifest : dict
        The manifest, as :func:`read_manifest` returns it or as derive builds it.

    Returns
    -------
    str
        The file's text, indented by 2, ending in a newline.
    """
    return json.dumps(json_safe(manifest), indent=2, sort_keys=True, allow_nan=False) + "\n"


_NON_FINITE = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}


def _number(x):
    """A manifest number: a float, or one of the strings "inf", "-inf", "nan" (strict JSON), or null (-> nan)."""
    if x is None:
        return math.nan
    if isinstance(x, str):
        if x not in _NON_FINITE:
            raise ValueError(f"expected a number or 'inf', '-inf', 'nan', got {x!r}")
        return _NON_FINITE[x]
    return float(x)


def _decode_numbers(manifest: dict) -> None:
    """Joint limits written as strings (strict JSON) back to floats, in the manifest and in its spec."""
    manifest["limits"] = [[_number(lo), _number(hi)] for lo, hi in manifest.get("limits", [])]
    # effort and velocity limits per joint (N m or N, rad/s or m/s); older manifests have none: unlimited
    unlimited = ["inf"] * len(manifest.get("joints", []))
    for key in ("efforts", "velocity_limits"):  # an effort may be a [lower, upper] pair (asymmetric)
        manifest[key] = [[_number(x) for x in v] if isinstance(v, list) else _number(v) for v in manifest.get(key, unlimited)]
    for chain in manifest.get("spec", {}).get("chains", []):
        for link in chain.get("links", []):
            joint = link.get("joint") or {}
            for key in ("lower", "upper", "effort", "velocity", "effort_lower"):
                if key in joint:
                    joint[key] = _number(joint[key])
    closure = manifest.get("closure")
    if closure and "condition_at_reference" in closure:
        closure["condition_at_reference"] = _number(closure["condition_at_reference"])


def read_manifest(directory: Path) -> dict:
    """Read ``manifest.json`` and check every listed file against its sha256.

    The file is strict JSON: an unlimited joint limit (``limits`` and the spec's joint
    ``lower``/``upper``) is the string ``"inf"`` or ``"-inf"``; it is returned as the float
    ``+inf``/``-inf``. Older manifests that hold the non-standard literal ``Infinity`` read the same.

    Parameters
    ----------
    directory : pathlib.Path
        The model folder.

    Returns
    -------
    dict
        The manifest, checked against the schema (:func:`~impulsekit.core.manifest_schema.check_manifest`),
        with limits, efforts and velocity limits as floats.

    Raises
    ------
    ArtifactError
        No manifest, not UTF-8 or not JSON, wrong format version, a schema problem, or a listed
        file (function or exported C source) missing, a symbolic link or changed since generation.
    """
    path = directory / MANIFEST
    if not path.is_file():
        raise ArtifactError(f"{directory}: no {MANIFEST}; not a generated model directory (run impulsekit derive SPEC)")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ArtifactError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise ArtifactError(f"{path}: cannot read ({exc.strerror or exc})") from None
    try:
        manifest = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ArtifactError(f"{path}: not valid JSON ({exc})") from None
    except RecursionError:
        raise ArtifactError(f"{path}: not valid JSON (nested too deeply)") from None
    if not isinstance(manifest, dict):
        raise ArtifactError(f"{path}: top level: expected a JSON object, got {type(manifest).__name__}")
    if manifest.get("format") != FORMAT_VERSION:
        raise ArtifactError(f"{path}: format: expected {FORMAT_VERSION}, got {manifest.get('format')!r}")
    check_manifest(manifest, path)
    try:
        _decode_numbers(manifest)
    except (TypeError, ValueError) as exc:
        raise ArtifactError(f"{path}: limits: expected [lower, upper] numbers ({exc})") from None
    check_limits(manifest, path)
    check_declared_shapes(manifest, path)
    for name, entry in manifest["functions"].items():
        fpath = directory / entry["file"]
        if fpath.is_symlink():
            raise ArtifactError(f"{path}: functions.{name}: expected a file in the model folder, got a symbolic link {entry['file']}")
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
        if fpath.is_symlink():
            raise ArtifactError(f"{path}: c_sources.{rel}: expected a file in the model folder, got a symbolic link")
        if not fpath.is_file():
            raise ArtifactError(f"{path}: c_sources.{rel}: expected the exported C file, got no such file")
        if hashlib.sha256(fpath.read_bytes()).hexdigest() != digest:
            raise ArtifactError(f"{fpath}: sha256: expected {digest[:16]}... from the manifest, got another (the file was changed after generation)")
    return manifest


def _show(x) -> str:
    return "NaN" if isinstance(x, float) and math.isnan(x) else repr(x)


def effort_bounds(manifest: dict) -> tuple[list[float], list[float]]:
    """(lower, upper) effort of every joint, N m or N, from the manifest's ``efforts`` (decoded).

    An entry is a positive number e (the limits -e..e; every manifest before asymmetric limits,
    and the bundled models) or a ``[lower, upper]`` pair with lower < 0 < upper.

    Parameters
    ----------
    manifest : dict
        The manifest as :func:`read_manifest` returns it.

    Returns
    -------
    lower, upper : list of float
        One per joint (``-inf``/``inf``: unlimited).
    """
    pairs = [(v[0], v[1]) if isinstance(v, list) else (-v, v) for v in manifest["efforts"]]
    return [lo for lo, _ in pairs], [hi for _, hi in pairs]


def check_limits(manifest: dict, path) -> None:
    """Refuse joint, effort and velocity limits no solver can use (NaN, crossed, non-positive).

    Each joint's ``limits`` entry is ``[lower, upper]`` with neither NaN, ``lower <= upper``,
    ``lower < +inf`` and ``upper > -inf`` (``-inf``/``+inf`` on an open side: an unlimited joint
    is written ``["-inf", "inf"]``). ``efforts`` and ``velocity_limits`` hold one value per joint,
    each positive or ``inf`` (unlimited), never NaN.

    Parameters
    ----------
    manifest : dict
        The manifest, its numbers decoded to floats (as :func:`read_manifest` holds it).
    path : str or path-like
        The manifest's path, for messages.

    Raises
    ------
    ArtifactError
        ``path: limits[i] (joint 'name'): expected ..., got ...``: the first limit that is wrong.
    """
    joints = manifest["joints"]
    for i, (lo, hi) in enumerate(manifest["limits"]):
        if math.isnan(lo) or math.isnan(hi) or not lo <= hi or lo == math.inf or hi == -math.inf:
            raise ArtifactError(
                f"{path}: limits[{i}] (joint {joints[i]!r}): expected [lower, upper] with lower <= upper, not NaN "
                f"('-inf'/'inf' for an open side), got [{_show(lo)}, {_show(hi)}]"
            )
    for key, what in (("efforts", "effort limit"), ("velocity_limits", "velocity limit")):
        values = manifest[key]
        if len(values) != len(joints):
            raise ArtifactError(f"{path}: {key}: expected {len(joints)} values (one per joint), got {len(values)}")
        for i, v in enumerate(values):
            if key == "efforts" and isinstance(v, list):
                if len(v) != 2 or not v[0] < 0 < v[1]:  # NaN fails too
                    raise ArtifactError(f"{path}: efforts[{i}] (joint {joints[i]!r}): expected a positive effort limit or [lower, upper] "
                                        f"with lower < 0 < upper, got [{', '.join(_show(x) for x in v)}]")
                continue
            if isinstance(v, list) or not v > 0:  # NaN fails too
                raise ArtifactError(
                    f"{path}: {key}[{i}] (joint {joints[i]!r}): expected a positive {what} ('inf' when unlimited), got {_show(v)}"
                )


# The shape of every argument the generated functions have (modeling.sx.functions.function_table),
# by argument name: "N" every joint, "n" the independent joints, "m" the task dimension, "nn" n^2;
# a lower-case letter other than those is a free size that must agree across the model's functions
# (a closed chain's closure rows); None: not checked (the file still has to match the manifest).
_SHAPES: dict[str, tuple] = {
    "q": ("N", 1), "joints": ("N", 1), "qd": ("n", 1), "qdd": ("n", 1), "tau": ("n", 1),
    "direction": ("m", 1), "velocity": ("m", 1), "object_velocity": ("m", 1),
    "speed": (1, 1), "restitution": (1, 1), "workpiece_inverse_mass": (1, 1), "cutting_force": (1, 1),
    "impulse": (1, 1), "mobility": (1, 1), "effective_mass": (1, 1),
    "impulse_vector": ("m", 1), "velocity_jump": ("n", 1), "joint_velocity_jump": ("N", 1),
    "inertia": ("n", "n"), "inertia_power": ("n", "nn"), "gravity": ("n", 1),
    "contact_velocity": ("m", 1), "drift": ("m", 1), "contact_position": ("m", 1),
    "contact_jacobian": ("m", "n"), "contact_hessian": ("m", "nn"),
    "frame_origins": ("m", None), "com_positions": ("m", None),
    "internal_force": ("m", "N"), "internal_moment": (None, "N"),
    "residual": ("c", 1), "jacobian": ("c", "N"), "closure_impulse": ("c", 1),
    "joint_jacobian": ("N", "n"), "joint_hessian": ("N", "nn"),
}  # fmt: skip
_DIM_WORDS = {"N": "joints", "n": "independent joints", "nn": "(independent joints)^2", "m": "task_dim"}


def check_declared_shapes(manifest: dict, path) -> None:
    """Refuse a manifest whose declared argument shapes disagree with its joints and task dimension.

    Every input and output the generated functions have (``q``/``joints``, ``gravity``,
    ``inertia``, ...) has a known shape in the model's sizes: every joint (``len(joints)``), the
    independent joints (``len(independent)``), the task dimension (``task_dim``); a closed
    chain's closure rows must agree between ``residual``, ``jacobian`` and ``closure_impulse``.
    Arguments of other names are not checked here (their files still must match the manifest,
    :func:`check_functions`).

    Parameters
    ----------
    manifest : dict
        The manifest, checked against the schema (as :func:`read_manifest` holds it).
    path : str or path-like
        The manifest's path, for messages.

    Raises
    ------
    ArtifactError
        ``path: functions.gravity.outputs[0].shape: expected [3, 1] (gravity: independent
        joints x 1), got [5, 1]``: the first shape that is wrong.
    """
    n_all = len(manifest["joints"])
    n = len(manifest.get("independent", manifest["joints"]))
    dims: dict = {"N": n_all, "n": n, "nn": n * n, "m": manifest["task_dim"]}
    for fname, entry in manifest["functions"].items():
        for side in ("inputs", "outputs"):
            for i, arg in enumerate(entry[side]):
                want = _SHAPES.get(arg["name"])
                if want is None:
                    continue
                shape = arg["shape"]
                for k, d in enumerate(want):
                    if d is None:
                        continue
                    if isinstance(d, str):
                        dims.setdefault(d, shape[k])  # a free size: the first seen fixes it
                    expected = dims[d] if isinstance(d, str) else d
                    if shape[k] != expected:
                        words = " x ".join("any" if x is None else _DIM_WORDS.get(x, "closure rows") if isinstance(x, str) else str(x) for x in want)
                        shown = [dims.get(x, "?") if isinstance(x, str) else "any" if x is None else x for x in want]
                        raise ArtifactError(
                            f"{path}: functions.{fname}.{side}[{i}].shape: expected {shown} ({arg['name']}: {words}), got {shape}"
                        )


def _signature_problem(where: Path, fname: str, entry: dict, name: str, signature) -> str | None:
    """The first disagreement of a function's name and arguments with its manifest entry, as one line; None if none."""
    if name != fname:
        return f"{where}: name: expected {fname!r} (the manifest's functions.{fname}), got {name!r}"
    for side, (names, shapes) in zip(("inputs", "outputs"), signature):
        declared = entry[side]
        if list(names) != [a["name"] for a in declared]:
            return f"{where}: {side}: expected {[a['name'] for a in declared]} from the manifest, got {list(names)}"
        for i, a in enumerate(declared):
            if list(shapes[i]) != a["shape"]:
                return f"{where}: {side}[{i}] {a['name']!r} shape: expected {a['shape']} from the manifest, got {list(shapes[i])}"
    return None


def _signature(f: ca.Function):
    return tuple(
        ([name(i) for i in range(count)], [size(i) for i in range(count)])
        for count, name, size in ((f.n_in(), f.name_in, f.size_in), (f.n_out(), f.name_out, f.size_out))
    )


def check_functions(directory: Path, manifest: dict, functions: Mapping[str, ca.Function]) -> None:
    """Refuse functions that are not the ones the manifest declares: name, argument names and shapes.

    The sha256 only proves a file is the one the manifest lists; this proves the file holds the
    function listed under that name (two entries swapped, file and hash, are refused) with the
    inputs and outputs, in order and shape, the manifest declares (:func:`check_declared_shapes`
    ties those to the joint count). Cheap: it reads each function's signature only (of a
    :class:`LazyFunctions`, the signature its records' heads declare, without reading a graph).

    Parameters
    ----------
    directory : pathlib.Path
        The model folder, for messages.
    manifest : dict
        Its manifest, as :func:`read_manifest` returns it.
    functions : Mapping of str to casadi.Function
        The loaded functions, by the manifest's names.

    Raises
    ------
    ArtifactError
        ``folder/file.casadi: field: expected ... from the manifest, got ...``: the first
        disagreement.
    """
    for fname, entry in manifest["functions"].items():
        if isinstance(functions, LazyFunctions):
            h = functions.header(fname)
            name, signature = h.name, ((h.name_in, h.shape_in), (h.name_out, h.shape_out))
        else:
            f = functions[fname]
            name, signature = f.name(), _signature(f)
        problem = _signature_problem(directory / entry["file"], fname, entry, name, signature)
        if problem:
            raise ArtifactError(problem)


_FUNCTIONS: dict[str, ca.Function] = {}
"""Functions already read, by the sha256 of their file's text (a function is immutable)."""
_FUNCTIONS_LOCK = threading.Lock()


class LazyFunctions(Mapping):
    """A model folder's casadi functions by name, each read from its verified bytes on first use.

    Built by :func:`load_functions`, which has checked every file's sha256 against the manifest
    and every record's head (:func:`impulsekit.core.casadi_record.read_header`: its class,
    options, name and signature against the manifest) and keeps the bytes it hashed. Looking a
    function up reads its expression graph through the whitelist
    (:func:`~impulsekit.core.casadi_record.read_function`) from those very bytes, checks its
    signature once more, keeps it and lets the bytes go. Safe across threads: one read per
    function, whichever thread asks first.

    Iterating and ``len`` give the names alone; nothing is read until a value is asked for.

    Parameters
    ----------
    directory : pathlib.Path
        The model folder, for messages.
    entries : dict
        The manifest's ``functions`` (each entry's ``file``, ``sha256``, inputs and outputs).
    texts : dict of str to str
        Each function's file content, whose sha256 was compared with its entry's.
    headers : dict of str to impulsekit.core.casadi_record.Header
        Each record's checked head (:func:`impulsekit.core.casadi_record.read_header`).
    """

    def __init__(self, directory: Path, entries: dict, texts: dict[str, str], headers: dict):
        self._directory = directory
        self._entries = entries
        self._texts = texts
        self._headers = headers
        self._functions: dict[str, ca.Function] = {}
        self._lock = threading.Lock()

    def __getitem__(self, name: str) -> ca.Function:
        f = self._functions.get(name)
        if f is not None:
            return f
        if name not in self._entries:
            raise KeyError(name)
        with self._lock:  # one read per function: the graph of a 20-joint model's function takes seconds
            f = self._functions.get(name)
            if f is None:
                f = self._functions[name] = self._read(name)
                del self._texts[name]
        return f

    def _read(self, name: str) -> ca.Function:
        entry = self._entries[name]
        path = self._directory / entry["file"]
        text = self._texts[name]
        key = entry["sha256"]  # the hash of these bytes (load_functions compared them)
        with _FUNCTIONS_LOCK:
            f = _FUNCTIONS.get(key)
        if f is None:
            f = read_function(text, str(path))
            with _FUNCTIONS_LOCK:
                if len(_FUNCTIONS) > 512:
                    _FUNCTIONS.clear()
                _FUNCTIONS[key] = f
        problem = _signature_problem(path, name, entry, f.name(), _signature(f))
        if problem:  # the head said otherwise: a record whose head and body disagree
            raise ArtifactError(problem)
        return f

    def header(self, name: str):
        """The checked head of function ``name``'s record, read at load.

        Parameters
        ----------
        name : str
            The function's name.

        Returns
        -------
        impulsekit.core.casadi_record.Header
            Its name, argument names and shapes.
        """
        return self._headers[name]

    def input_names(self, name: str) -> tuple[str, ...]:
        """Function ``name``'s input names, from its record's head (nothing read).

        Parameters
        ----------
        name : str
            The function's name.

        Returns
        -------
        tuple of str
            The input names, in order.
        """
        return self._headers[name].name_in

    def loaded(self) -> list[str]:
        """The functions built so far.

        Returns
        -------
        list of str
            Their names, sorted.
        """
        return sorted(self._functions)

    def __iter__(self):
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, name) -> bool:
        return name in self._entries

    def __repr__(self) -> str:
        return f"<functions of {self._directory}: {len(self._functions)} of {len(self._entries)} read>"


def load_functions(directory: Path, manifest: dict) -> LazyFunctions:
    """The casadi functions of a verified model folder, by name, each read on first use.

    Every file is read now and its bytes compared with the manifest's sha256 (a file changed
    since :func:`read_manifest` looked is refused here, never read later), and its record's
    head checked (:func:`impulsekit.core.casadi_record.read_header`: an SXFunction without
    ``jit``, options or embedded functions, with the name and the inputs and outputs, in order
    and shape, the manifest declares: :func:`check_functions`). Its expression graph is read
    by :func:`impulsekit.core.casadi_record.read_function` when the function is first looked
    up (:class:`LazyFunctions`): checked to be whitelisted operations and rebuilt with the
    project's options, never passed to casadi's deserializer, so a folder cannot make loading
    run a compiler or load a library.

    Parameters
    ----------
    directory : pathlib.Path
        The model folder.
    manifest : dict
        Its manifest, as :func:`read_manifest` returns it (files already verified).

    Returns
    -------
    LazyFunctions
        Every function the manifest lists, by name.

    Raises
    ------
    ArtifactError
        A function file changed since the manifest was read, is not casadi's text
        serialization, holds something refused in its head, or is not the function the
        manifest declares (:func:`check_functions`). A refusal inside a function's graph
        (an operation outside the whitelist, a record not in derive's form) is raised when
        that function is first looked up.
    """
    texts, headers = {}, {}
    for name, entry in manifest["functions"].items():
        path = directory / entry["file"]
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise ArtifactError(f"{path}: cannot read ({exc.strerror or exc})") from None
        digest = hashlib.sha256(data).hexdigest()
        if digest != entry["sha256"]:
            raise ArtifactError(
                f"{path}: sha256: expected {entry['sha256'][:16]}... from the manifest, got {digest[:16]}... "
                "(the file was changed after generation; regenerate with impulsekit derive)"
            )
        try:
            text = data.decode("ascii")
        except UnicodeDecodeError:
            raise ArtifactError(f"{path}: refused: not casadi's text serialization (bytes other than letters)") from None
        texts[name] = text
        headers[name] = read_header(text, str(path))
    out = LazyFunctions(directory, dict(manifest["functions"]), texts, headers)
    check_functions(directory, manifest, out)
    return out


@dataclass(frozen=True)
class ModelArtifact:
    """A model in memory, as the C code generator needs it: name, casadi functions, manifest facts.

    ``units[function][argument]`` is a unit string, or a list of them (one per joint).
    ``limits`` are floats (``+-inf`` when unlimited); ``reference`` is a closed chain's assembled
    reference posture (every joint), else None. ``source`` names the model in messages.

    Parameters
    ----------
    name : str
        The model's name.
    functions : Mapping of str to casadi.Function
        The generated functions, by name.
    descriptions : Mapping of str to str
        One line describing each function.
    units : Mapping of str to Mapping of str to str or list of str
        ``units[function][argument]``: the unit of each input and output.
    spec_sha256 : str
        sha256 of the spec's canonical JSON.
    tools : Mapping of str to str
        Versions of the tools that made the model (:func:`tool_versions`).
    planar : bool
        The model moves in the x-y plane (task dimension 2).
    closed : bool
        The model has closure constraints (closed chains).
    joints : tuple of str
        Every joint's name, in the model's order.
    joint_types : tuple of str
        ``"revolute"`` or ``"prismatic"`` for each joint.
    independent : tuple of str
        The independent joints (all joints for an open chain).
    task_dim : int
        2 (planar) or 3 (spatial).
    limits : tuple of tuple of float
        ``(lower, upper)`` of each joint, rad or m; ``+-inf`` when unlimited.
    reference : tuple of float or None
        A closed chain's assembled reference posture (every joint, rad or m), else None.
    total_mass : float
        The sum of the link masses, kg (1.0 when the manifest has no spec).
    source : str
        What names the model in messages (its folder, or its name).
    parameters : tuple of (str, float, str), optional
        A parametric model's base parameters (the input ``p``): name, default and unit, in order.
    """

    name: str
    functions: Mapping[str, ca.Function] = field(repr=False)
    descriptions: Mapping[str, str]
    units: Mapping[str, Mapping[str, object]]
    spec_sha256: str
    tools: Mapping[str, str]
    planar: bool
    closed: bool
    joints: tuple[str, ...]
    joint_types: tuple[str, ...]
    independent: tuple[str, ...]
    task_dim: int
    limits: tuple[tuple[float, float], ...]
    reference: tuple[float, ...] | None
    total_mass: float
    source: str
    parameters: tuple[tuple[str, float, str], ...] = ()

    @classmethod
    def from_manifest(cls, manifest: dict, functions: Mapping[str, ca.Function], source: str | None = None) -> ModelArtifact:
        """The artifact of a manifest (as written, or as :func:`read_manifest` returns it) and its functions.

        Parameters
        ----------
        manifest : dict
            The model's manifest.
        functions : Mapping of str to casadi.Function
            At least every function the manifest lists, by name.
        source : str, optional
            What names the model in messages; the manifest's model name by default.

        Returns
        -------
        ModelArtifact
            The artifact.

        Raises
        ------
        ArtifactError
            A function the manifest lists is not given.
        """
        entries = manifest["functions"]
        missing = sorted(set(entries) - set(functions))
        if missing:
            raise ArtifactError(f"{source or manifest['model']}: functions {', '.join(missing)} are in the manifest but not given")
        units = {
            name: {a["name"]: a.get("unit", "") for a in entry["inputs"] + entry["outputs"]} for name, entry in entries.items()
        }
        ref = (manifest.get("closure") or {}).get("reference")
        spec = manifest.get("spec", {})
        return cls(
            name=manifest["model"],
            functions={name: functions[name] for name in entries},
            descriptions={name: entry.get("description", "") for name, entry in entries.items()},
            units=units,
            spec_sha256=manifest["spec_sha256"],
            tools=dict(manifest.get("tools", {})),
            planar=bool(manifest["planar"]),
            closed=bool(manifest.get("closed", False)),
            joints=tuple(manifest["joints"]),
            joint_types=tuple(manifest["joint_types"]),
            independent=tuple(manifest.get("independent", manifest["joints"])),
            task_dim=int(manifest["task_dim"]),
            limits=tuple((float(lo), float(hi)) for lo, hi in manifest["limits"]),
            reference=None if ref is None else tuple(float(x) for x in ref),
            total_mass=sum(lk["mass"] for ch in spec.get("chains", []) for lk in ch["links"]) or 1.0,
            source=source or manifest["model"],
            parameters=tuple((r["name"], float(r["value"]), r.get("unit", "")) for r in manifest.get("parameters") or []),
        )


def load_artifact(directory: str | Path) -> ModelArtifact:
    """The artifact of a model folder: :func:`read_manifest` (verified) and its deserialized functions.

    Parameters
    ----------
    directory : str or path-like
        The model folder.

    Returns
    -------
    ModelArtifact
        The artifact, with ``source`` the folder's path.

    Raises
    ------
    ArtifactError
        The folder is not a valid generated model (see :func:`read_manifest`, :func:`load_functions`).
    """
    directory = Path(directory)
    manifest = read_manifest(directory)
    return ModelArtifact.from_manifest(manifest, load_functions(directory, manifest), source=str(directory))


def file_sha256(path: Path) -> str:
    """The sha256 of a file's bytes (streamed: a large file is never read whole).

    Parameters
    ----------
    path : pathlib.Path
        The file.

    Returns
    -------
    str
        Hex digest.
    """
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
