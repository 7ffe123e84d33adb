"""The schema of ``manifest.json``: the type and shape of every field the runtime reads.

:func:`check_manifest` runs on the parsed JSON before anything uses it, so a broken or hostile
manifest gives one :class:`ArtifactError` line naming the file and the field (``functions.inertia.
inputs[0].shape: expected [rows, cols] whole numbers, got [3]``), never a ``KeyError`` or a
reshape error later on.
"""

from __future__ import annotations

import math
import re
from pathlib import PurePosixPath

from impulsekit.core.errors import ArtifactError

_NAME = re.compile(r"[a-z][a-z0-9_]*\Z")
_SHA = re.compile(r"[0-9a-f]{64}\Z")
_FILE = re.compile(r"[A-Za-z0-9_]+\.casadi\Z")
_NON_FINITE = ("inf", "-inf", "nan")
_MAX_DIM = 100_000


_MISSING = object()


class _Bad(Exception):
    def __init__(self, field: str, expected: str, got):
        text = "nothing" if got is _MISSING else repr(got)
        super().__init__(f"{field}: expected {expected}, got {text if len(text) <= 60 else text[:57] + '...'}")


def _is_int(x) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _is_number(x) -> bool:
    """A manifest number: JSON number, or "inf"/"-inf"/"nan" (strict JSON), or null (nan)."""
    if x is None or (isinstance(x, str) and x in _NON_FINITE):
        return True
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _need(m: dict, key: str, field: str, ok, expected: str, optional: bool = False):
    if key not in m:
        if optional:
            return None
        raise _Bad(field, expected, _MISSING)
    if not ok(m[key]):
        raise _Bad(field, expected, m[key])
    return m[key]


def _str_list(x) -> bool:
    return isinstance(x, list) and all(isinstance(s, str) for s in x)


def _arguments(entry: dict, field: str) -> None:
    for side in ("inputs", "outputs"):
        args = _need(entry, side, f"{field}.{side}", lambda x: isinstance(x, list), "a list of arguments")
        for i, a in enumerate(args):
            where = f"{field}.{side}[{i}]"
            if not isinstance(a, dict):
                raise _Bad(where, "an object with name, shape and unit", a)
            _need(a, "name", f"{where}.name", lambda x: isinstance(x, str) and x, "a name")
            _need(
                a, "shape", f"{where}.shape",
                lambda x: isinstance(x, list) and len(x) == 2 and all(_is_int(v) and 0 <= v <= _MAX_DIM for v in x),
                "[rows, cols] whole numbers",
            )  # fmt: skip
            _need(a, "unit", f"{where}.unit", lambda x: isinstance(x, str) or _str_list(x), "a unit or a list of units", optional=True)


def _functions(m: dict) -> None:
    funcs = _need(m, "functions", "functions", lambda x: isinstance(x, dict) and x, "an object of functions by name")
    for name, entry in funcs.items():
        field = f"functions.{name}"
        if not isinstance(entry, dict):
            raise _Bad(field, "an object with file, sha256, inputs and outputs", entry)
        _need(entry, "file", f"{field}.file", lambda x: isinstance(x, str) and _FILE.match(x), "a file name NAME.casadi in the model folder")
        _need(entry, "sha256", f"{field}.sha256", lambda x: isinstance(x, str) and _SHA.match(x), "64 hexadecimal digits")
        _need(entry, "description", f"{field}.description", lambda x: isinstance(x, str), "text", optional=True)
        _arguments(entry, field)


def _safe_relative(rel) -> bool:
    if not isinstance(rel, str) or not rel or "\\" in rel:
        return False
    p = PurePosixPath(rel)
    return not p.is_absolute() and ".." not in p.parts


def _closure(m: dict, n: int) -> None:
    closed = _need(m, "closed", "closed", lambda x: isinstance(x, bool), "true or false", optional=True)
    closure = m.get("closure")
    if closed and "closure" not in m["functions"]:
        raise _Bad("functions.closure", "the closure function of a closed chain", _MISSING)
    if closure is None:
        if closed:
            raise _Bad("closure", "the closure of a closed chain", _MISSING)
        return
    if not isinstance(closure, dict):
        raise _Bad("closure", "an object or null", closure)
    idx = lambda x: isinstance(x, list) and all(_is_int(i) and 0 <= i < n for i in x) and len(set(x)) == len(x)  # noqa: E731
    ind = _need(closure, "independent_index", "closure.independent_index", idx, f"distinct joint indices below {n}")
    dep = _need(closure, "dependent_index", "closure.dependent_index", idx, f"distinct joint indices below {n}", optional=not closed)
    if dep is not None and sorted(ind + dep) != list(range(n)):
        raise _Bad("closure.dependent_index", "the joints not in independent_index", dep)
    _need(
        closure, "reference", "closure.reference",
        lambda x: isinstance(x, list) and len(x) == n and all(_is_number(v) for v in x), f"{n} numbers (every joint)", optional=not closed,
    )  # fmt: skip
    _need(closure, "condition_at_reference", "closure.condition_at_reference", _is_number, "a number", optional=True)


def _spec(m: dict) -> None:
    spec = _need(m, "spec", "spec", lambda x: isinstance(x, dict), "an object", optional=True)
    if spec is None:
        return
    chains = _need(spec, "chains", "spec.chains", lambda x: isinstance(x, list), "a list of chains", optional=True) or []
    for c, chain in enumerate(chains):
        if not isinstance(chain, dict):
            raise _Bad(f"spec.chains[{c}]", "an object", chain)
        links = _need(chain, "links", f"spec.chains[{c}].links", lambda x: isinstance(x, list), "a list of links")
        for k, link in enumerate(links):
            where = f"spec.chains[{c}].links[{k}]"
            if not isinstance(link, dict):
                raise _Bad(where, "an object", link)
            _need(link, "mass", f"{where}.mass", lambda x: _is_int(x) or isinstance(x, float) and math.isfinite(x), "a finite mass in kg")
            joint = _need(link, "joint", f"{where}.joint", lambda x: x is None or isinstance(x, dict), "an object", optional=True) or {}
            for key in ("lower", "upper"):
                _need(joint, key, f"{where}.joint.{key}", _is_number, "a number", optional=True)
    contact = _need(spec, "contact", "spec.contact", lambda x: isinstance(x, dict), "an object", optional=True)
    if contact is not None:
        _need(contact, "chain", "spec.contact.chain", lambda x: isinstance(x, str), "a chain name", optional=True)


def _parameters(m: dict) -> None:
    """A parametric model's ``parameters``: one object per entry of the functions' input ``p``."""
    rows = _need(m, "parameters", "parameters", lambda x: isinstance(x, list), "a list of parameters", optional=True)
    for i, r in enumerate(rows or []):
        where = f"parameters[{i}]"
        if not isinstance(r, dict):
            raise _Bad(where, "an object with name, value, lower, upper and unit", r)
        _need(r, "name", f"{where}.name", lambda x: isinstance(x, str) and x.isidentifier(), "a parameter name")
        for key in ("value", "lower", "upper"):
            _need(r, key, f"{where}.{key}", lambda x: _is_number(x) and x is not None and x != "nan", "a number")
        _need(r, "unit", f"{where}.unit", lambda x: isinstance(x, str), "a unit", optional=True)
    sizes = {tuple(a["shape"]) for e in m["functions"].values() for a in e["inputs"] if a.get("name") == "p"}
    if rows is not None and sizes - {(len(rows), 1)}:
        raise _Bad("parameters", f"one entry per row of the functions' input p ({sorted(sizes)})", f"{len(rows)} entries")


def check_manifest(m, path) -> None:
    """Raise :class:`ArtifactError` (``path: field: expected ..., got ...``) unless ``m`` has the manifest's schema.

    Checked: ``model``, ``spec_sha256``, ``tools``, ``joints``, ``joint_types``, ``limits``
    (one ``[lower, upper]`` per joint), ``independent``, ``task_dim``, ``planar``, ``closed``,
    ``closure`` (indices in range, a reference per joint), ``functions`` (file names inside the
    folder, sha256, inputs and outputs with ``[rows, cols]`` shapes), ``c_sources`` (relative
    paths inside the folder) and the masses and limits of ``spec``.

    Parameters
    ----------
    m : object
        The parsed ``manifest.json`` (a dict when valid).
    path : str or path-like
        The manifest's path, for messages.

    Raises
    ------
    ArtifactError
        The first field that does not fit the schema.
    """
    try:
        if not isinstance(m, dict):
            raise _Bad("top level", "a JSON object", type(m).__name__)
        _need(m, "model", "model", lambda x: isinstance(x, str) and _NAME.match(x), "a model name [a-z][a-z0-9_]*")
        _need(m, "spec_sha256", "spec_sha256", lambda x: isinstance(x, str), "a hash")
        _need(m, "tools", "tools", lambda x: isinstance(x, dict) and all(isinstance(v, str) for v in x.values()), "an object of tool versions")
        joints = _need(m, "joints", "joints", lambda x: _str_list(x) and x and len(set(x)) == len(x), "a list of distinct joint names")
        n = len(joints)
        _need(m, "joint_types", "joint_types", lambda x: _str_list(x) and len(x) == n, f"{n} joint types (one per joint)")
        _need(
            m, "limits", "limits",
            lambda x: isinstance(x, list) and len(x) == n and all(isinstance(p, list) and len(p) == 2 and all(_is_number(v) for v in p) for p in x),
            f"{n} [lower, upper] pairs of numbers (one per joint)",
        )  # fmt: skip
        for key in ("efforts", "velocity_limits"):  # optional (older manifests: unlimited); an effort may be a [lower, upper] pair
            _need(m, key, key, lambda x, key=key: isinstance(x, list) and all(  # (the count: core.artifact.check_limits)
                _is_number(v) or (key == "efforts" and isinstance(v, list) and len(v) == 2 and all(_is_number(e) for e in v)) for v in x),
                f"a list of numbers, one per joint{' (or [lower, upper] pairs)' if key == 'efforts' else ''}", optional=True)
        _need(m, "independent", "independent", lambda x: _str_list(x) and set(x) <= set(joints), "a list of the model's joints", optional=True)
        _need(m, "task_dim", "task_dim", lambda x: _is_int(x) and 1 <= x <= 6, "a whole number 1 to 6")
        _need(m, "planar", "planar", lambda x: isinstance(x, bool), "true or false")
        _functions(m)
        _need(
            m, "c_sources", "c_sources",
            lambda x: isinstance(x, dict) and all(_safe_relative(k) and isinstance(v, str) and _SHA.match(v) for k, v in x.items()),
            "an object of relative paths inside the folder to sha256 digests", optional=True,
        )  # fmt: skip
        _need(m, "omitted_functions", "omitted_functions", lambda x: isinstance(x, dict) and all(isinstance(v, str) for v in x.values()),
              "an object of function names to reasons", optional=True)  # fmt: skip
        for key, what in (("armature", "kg m^2 or kg"), ("damping", "N m s/rad or N s/m"), ("frictionloss", "N m or N")):
            _need(m, key, key, lambda x: isinstance(x, list) and len(x) == n and all(
                (_is_int(v) or isinstance(v, float)) and math.isfinite(v) and v >= 0 for v in x),
                f"{n} non-negative finite numbers ({what}, one per joint)", optional=True)
        _need(m, "reader", "reader", lambda x: isinstance(x, str), "the reader's name", optional=True)
        _need(m, "skipped", "skipped", _str_list, "a list of what the source holds that the model does not use", optional=True)
        _closure(m, n)
        _spec(m)
        _parameters(m)
    except _Bad as exc:
        raise ArtifactError(f"{path}: {exc}") from None
