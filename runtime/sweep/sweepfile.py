"""The sweep file: TOML (see ``examples/sweep.toml``) read and validated into a :class:`Sweep`.

Every section is checked on its own and every problem is reported at once, in one
:class:`SweepError`, each naming its field (``model[1].limits.knee``, ``region[0].box``,
``materials[2]``), what was expected and what was found. Models are loaded here, so a
model name that does not resolve, or a joint it does not have, is a problem of the file.

Every number must be finite (a NaN or inf direction, angle or bound is a problem of its
field). An axis that repeats a value (``materials = ["soft", "soft"]``, ``directions = [[1, 0],
[2, 0]]``, two regions of the same shape) keeps its first occurrence and says so in a warning,
so that each case runs once. A sweep of more than ``max_cases`` cases (default
:data:`MAX_CASES`; the field ``max_cases`` or the argument of :func:`load_sweep` raise it) is
refused before any case is made, with the count and the limit.
"""

from __future__ import annotations

import json
import logging
import math
import os
import tomllib
from pathlib import Path

import numpy as np

from impulsekit.core import sizes
from impulsekit.core.errors import ImpulsekitError, Problem, SweepError
from impulsekit.model import Model, load, workpiece_inverse_mass
from impulsekit.optimize import Polytope, joint_index
from impulsekit.sweep.cases import DEFAULT_CHUNK, MAX_CASES, Sweep

log = logging.getLogger(__name__)

_FIELDS = {"name", "output", "models", "model", "region", "directions", "direction_angles_deg", "materials", "speeds", "restitution",
           "starts", "warm_starts", "chunk", "max_cases"}
_AXES = ("tool", "+tool", "-tool", "+x", "-x", "x", "+y", "-y", "y", "+z", "-z", "z")


class _Problems:
    """The problems found in one sweep file; calling it records one."""

    def __init__(self, src: str):
        self.src = src
        self.found: list[Problem] = []

    def __call__(self, fieldname: str, expected: str, got) -> None:
        self.found.append(Problem(self.src, fieldname, expected, repr(got) if not isinstance(got, str) else got))


def load_sweep(path: str | os.PathLike, max_cases: int | None = None) -> Sweep:
    """Read and validate a sweep file; every problem at once in a :class:`SweepError`.

    Parameters
    ----------
    path : str or os.PathLike
        The sweep file (TOML).
    max_cases : int, optional
        The largest number of cases accepted (default: the file's ``max_cases``, else
        :data:`MAX_CASES`); a larger sweep is refused before its cases are made.

    Returns
    -------
    Sweep
        The validated sweep, its axes' repeated values dropped.

    Raises
    ------
    SweepError
        Every problem of the file at once (missing file, invalid TOML, unknown or bad fields, too many cases).

    Examples
    --------
    One model, one pinned point, one direction and two materials: two cases.

    >>> import tempfile
    >>> from pathlib import Path
    >>> from impulsekit.sweep import load_sweep
    >>> tmp = tempfile.TemporaryDirectory()
    >>> path = Path(tmp.name) / "tiny.toml"
    >>> _ = path.write_text('''
    ... name = "tiny"
    ... output = "tiny.jsonl"
    ... materials = ["soft", "hard"]
    ... directions = [[1, 0]]
    ... starts = 4
    ... [[model]]
    ... name = "human_arm"
    ... [[region]]
    ... name = "stroke_centre"
    ... point = [0.5, -0.3]
    ... ''')
    >>> sweep = load_sweep(path)
    >>> [(c["model"], c["material"]) for c in sweep.cases()]
    [('human_arm', 'soft'), ('human_arm', 'hard')]
    >>> sweep.output.name
    'tiny.jsonl'
    >>> tmp.cleanup()
    """
    path = Path(path)
    src = str(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SweepError([Problem(src, "file", "an existing sweep file", "no such file")]) from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepError([Problem(src, "file", "valid TOML", str(exc))]) from None
    except UnicodeDecodeError as exc:
        raise SweepError([Problem(src, "file", "UTF-8 text", f"byte {exc.start} is not UTF-8")]) from None
    except (IsADirectoryError, PermissionError) as exc:
        raise SweepError([Problem(src, "file", "a readable sweep file", exc.strerror or type(exc).__name__)]) from None
    bad = _Problems(src)
    for k in data:
        if k not in _FIELDS:
            bad(k, f"one of the sweep fields ({', '.join(sorted(_FIELDS))})", f"unknown field {k!r}")
    name, output = _name_and_output(data, path, bad)
    limit = _max_cases(data, max_cases, bad)
    models, loaded = _models(data, bad)
    dims = {m["task_dim"] for m in models}
    planar_all = bool(models) and all(m["planar"] for m in models)
    regions = _regions(data, dims, planar_all, bad)
    directions, n_dir = _directions(data, dims, planar_all, limit, bad)
    materials = _materials(data, bad)
    speeds, e, ints = _numbers_section(data, bad)
    repeats: list[str] = []
    models = _unique(src, "models" if "models" in data else "model", models, lambda m: {k: v for k, v in m.items() if k != "name"}, repeats)
    regions = _unique(src, "region", regions, lambda r: {k: v for k, v in r.items() if k != "name"}, repeats)
    directions = _unique(src, "directions" if "directions" in data else "direction_angles_deg", directions, _direction_key, repeats)
    materials = _unique(src, "materials", materials, _material_key, repeats)
    speeds = _unique(src, "speeds", speeds, float, repeats)
    n_dir = len(directions) if directions else n_dir
    counts = [("model", len(models)), ("region", len(regions)), ("direction", n_dir), ("material", len(materials)), ("speed", len(speeds))]
    total = math.prod(n for _, n in counts)
    if total > limit:
        bad("cases", f"at most {limit} cases (raise the limit with max_cases = N in the sweep file, or --max-cases N)",
            f"{total} ({' x '.join(f'{n} {what}' + ('s' if n != 1 else '') for what, n in counts)})")
    if bad.found:
        raise SweepError(bad.found)
    hashes = {m["name"]: loaded[m["name"]].manifest.get("spec_sha256", "") for m in models}
    return Sweep(name, path, output, models, regions, directions, materials, [float(v) for v in speeds], float(e), ints["starts"],
                 ints["warm_starts"], ints["chunk"], hashes, repeats)


def _max_cases(data: dict, given: int | None, bad: _Problems) -> int:
    """The case limit: the argument, else the file's ``max_cases``, else :data:`MAX_CASES`."""
    for where, v in (("--max-cases", given), ("max_cases", data.get("max_cases"))):
        if v is None:
            continue
        if isinstance(v, int) and not isinstance(v, bool) and v >= 1:
            return v
        bad(where, "an integer >= 1 (the largest number of cases a sweep may have)", v)
    return MAX_CASES


def _unique(src: str, axis: str, values: list, key, repeats: list[str]) -> list:
    """``values`` without repeats (by ``key``), keeping first occurrences; each repeat is logged and noted in ``repeats``."""
    seen: dict[str, int] = {}
    out, dropped = [], []
    for i, v in enumerate(values):
        k = json.dumps(key(v), sort_keys=True)
        if k in seen:
            dropped.append(f"{axis}[{i}] = {_show(v)} (same as {axis}[{seen[k]}])")
            continue
        seen[k] = i
        out.append(v)
    if dropped:
        msg = f"{src}: {axis}: dropped repeated value{'s' if len(dropped) > 1 else ''} {', '.join(dropped)}; each case runs once"
        log.warning("%s", msg)
        repeats.append(msg)
    return out


def _show(v) -> str:
    if isinstance(v, dict):
        return v.get("name", json.dumps(v))
    return json.dumps(v) if not isinstance(v, float) else f"{v:g}"


def _direction_key(d):
    """Directions are the same if they are the same axis name or the same unit vector (to 12 digits)."""
    if isinstance(d, str):
        return d.lstrip("+")
    norm = math.hypot(*d)
    return [round(v / norm, 12) + 0.0 for v in d]


def _material_key(mat) -> float:
    """Materials are the same if they give the same workpiece mass ("soft" and 0.35 kg)."""
    try:
        return workpiece_inverse_mass(mat)
    except ImpulsekitError:  # reported by _materials
        return repr(mat)


def _name_and_output(data: dict, path: Path, bad: _Problems) -> tuple[str, Path]:
    """The sweep's name (default: the file's stem) and its results file (relative to the sweep file)."""
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not name:
        bad("name", "a non-empty string", name)
        name = path.stem
    out = data.get("output", f"{path.stem}.jsonl")
    if not isinstance(out, str) or not out:
        bad("output", "a results file path (JSON lines)", out)
        out = f"{path.stem}.jsonl"
    return name, (path.parent / out) if not Path(out).is_absolute() else Path(out)


# ----------------------------------------------------------------------------- models


def _models(data: dict, bad: _Problems) -> tuple[list[dict], dict[str, Model]]:
    """The models (``models = [NAME, ...]`` or ``[[model]]`` tables), each loaded once, and the loaded models by name."""
    raw_models = []
    if "models" in data and "model" in data:
        bad("models", "either models = [...] or [[model]] tables, not both", "both")
    if "models" in data:
        if not isinstance(data["models"], list) or not data["models"]:
            bad("models", "a non-empty list of model names", data["models"])
        else:
            raw_models = [(f"models[{i}]", {"name": m} if isinstance(m, str) else m) for i, m in enumerate(data["models"])]
    elif "model" in data:
        if not isinstance(data["model"], list) or not data["model"]:
            bad("model", "[[model]] tables with a name", data["model"])
        else:
            raw_models = [(f"model[{i}]", m) for i, m in enumerate(data["model"])]
    else:
        bad("models", "models = [\"NAME\", ...] or [[model]] tables", "neither")
    models: list[dict] = []
    loaded: dict[str, Model] = {}
    for where, m in raw_models:
        entry = _model(where, m, loaded, bad)
        if entry is not None:
            models.append(entry)
    return models, loaded


def _model(where: str, m, loaded: dict[str, Model], bad: _Problems) -> dict | None:
    """One model table: its name loaded (into ``loaded``), its limits, tool angle and internal bounds checked."""
    if not isinstance(m, dict) or not isinstance(m.get("name"), str):
        bad(f"{where}.name", "a model name or generated/<model>/ path", m)
        return None
    for k in m:
        if k not in ("name", "limits", "tool_angle", "internal"):
            bad(f"{where}.{k}", "name, limits, tool_angle or internal", f"unknown field {k!r}")
    try:
        model = loaded.get(m["name"]) or load(m["name"])
    except ImpulsekitError as exc:
        bad(f"{where}.name", "a bundled model or a generated/<model>/ directory", str(exc))
        return None
    loaded[m["name"]] = model
    entry: dict = {"name": m["name"], "path": str(model.path.resolve()), "task_dim": model.task_dim, "planar": model.planar}
    if "limits" in m:
        lim = _limits(where, model, m["limits"], bad)
        if lim is not None:
            entry["limits"] = lim
    if "tool_angle" in m:
        ta = m["tool_angle"]
        if not model.planar:
            bad(f"{where}.tool_angle", "a planar model (tool angle bounds)", f"{model.name} is spatial")
        elif not (_numbers(ta, 2) and ta[0] <= ta[1] and ta[1] - ta[0] < 2 * math.pi):
            bad(f"{where}.tool_angle", "[LO, HI] in rad with LO <= HI < LO + 2 pi", ta)
        else:
            entry["tool_angle"] = [float(ta[0]), float(ta[1])]
    if "internal" in m:
        entry["internal"] = _internal(where, model, m["internal"], bad)
    return entry


def _limits(where: str, model: Model, lim, bad: _Problems) -> dict | None:
    """``limits = {JOINT = [LO, HI], ...}``: the valid ones by joint name (None if not a table)."""
    if not isinstance(lim, dict):
        bad(f"{where}.limits", "a table JOINT = [LO, HI]", lim)
        return None
    ok = {}
    for jn, pair in lim.items():
        try:
            j = joint_index(model, jn, f"{where}.limits")
        except ImpulsekitError as exc:
            bad(f"{where}.limits.{jn}", f"a joint of {model.name} ({', '.join(model.joints)})", str(exc).split(": ", 1)[-1])
            continue
        if not (_numbers(pair, 2) and pair[0] < pair[1]):
            bad(f"{where}.limits.{jn}", "[LO, HI] with LO < HI", pair)
            continue
        ok[model.joints[j]] = [float(pair[0]), float(pair[1])]
    return ok


def _internal(where: str, model: Model, items, bad: _Problems) -> list[dict]:
    """``internal = [{joint = NAME, force = LIMIT and/or moment = LIMIT}, ...]``: the valid bounds."""
    ok_items = []
    if not isinstance(items, list):
        bad(f"{where}.internal", "a list of {joint = NAME, force = LIMIT and/or moment = LIMIT}", items)
        items = []
    for i, it in enumerate(items):
        w = f"{where}.internal[{i}]"
        if not isinstance(it, dict) or "joint" not in it or not ({"force", "moment"} & set(it)):
            bad(w, "{joint = NAME, force = LIMIT and/or moment = LIMIT}", it)
            continue
        try:
            j = joint_index(model, it["joint"], w)
        except ImpulsekitError as exc:
            bad(f"{w}.joint", f"a joint of {model.name}", str(exc).split(": ", 1)[-1])
            continue
        rec = {"joint": model.joints[j]}
        for kind in ("force", "moment"):
            if kind in it:
                if not (isinstance(it[kind], (int, float)) and not isinstance(it[kind], bool) and math.isfinite(it[kind]) and it[kind] > 0):
                    bad(f"{w}.{kind}", "a positive limit (N s or N m s)", it[kind])
                else:
                    rec[kind] = float(it[kind])
        ok_items.append(rec)
    return ok_items


# ----------------------------------------------------------------------------- regions and directions


def _regions(data: dict, dims: set[int], planar_all: bool, bad: _Problems) -> list[dict]:
    """The ``[[region]]`` tables (default: one region, anywhere)."""
    regions: list[dict] = []
    raw_regions = data.get("region", [])
    if not isinstance(raw_regions, list):
        bad("region", "[[region]] tables", raw_regions)
        raw_regions = []
    names: set = set()
    for i, r in enumerate(raw_regions):
        reg = _region(f"region[{i}]", i, r, names, dims, planar_all, bad)
        if reg is not None:
            regions.append(reg)
    if not raw_regions:
        regions.append({"name": "anywhere"})
    return regions


def _region(w: str, i: int, r, names: set, dims: set[int], planar_all: bool, bad: _Problems) -> dict | None:
    """One region table: a unique name and exactly one of box, polygon, point (None if invalid)."""
    if not isinstance(r, dict):
        bad(w, "a table with a name and one of box, polygon, point", r)
        return None
    rn = r.get("name", f"region{i}")
    if not isinstance(rn, str) or rn in names:
        bad(f"{w}.name", "a unique region name", rn)
    names.add(rn)
    kinds = [k for k in ("box", "polygon", "point") if k in r]
    for k in r:
        if k not in ("name", "box", "polygon", "point"):
            bad(f"{w}.{k}", "name, box, polygon or point", f"unknown field {k!r}")
    if len(kinds) != 1:
        bad(w, "exactly one of box, polygon, point", ", ".join(kinds) or "none")
        return None
    kind = kinds[0]
    val = r[kind]
    if kind == "box":
        okn = _numbers(val, 4) or _numbers(val, 6)
        if not okn or any(not val[2 * k] < val[2 * k + 1] for k in range(len(val) // 2)):
            bad(f"{w}.box", "[XMIN, XMAX, YMIN, YMAX] (or with ZMIN, ZMAX) with each min < max", val)
            return None
        if len(val) == 6 and 2 in dims:
            bad(f"{w}.box", "4 numbers for a planar model", val)
            return None
        return {"name": rn, "box": [float(v) for v in val]}
    if kind == "polygon":
        if not planar_all:
            bad(f"{w}.polygon", "planar models only (a spatial region is a box)", val)
            return None
        if not (isinstance(val, list) and len(val) >= 3 and all(_numbers(p, 2) for p in val)):
            bad(f"{w}.polygon", "at least 3 vertices [[X, Y], ...]", val)
            return None
        try:
            Polytope.from_vertices(val)
        except ImpulsekitError as exc:
            bad(f"{w}.polygon", "the vertices of a convex polygon in order", str(exc).split(": ", 1)[-1])
            return None
        return {"name": rn, "polygon": [[float(a), float(b)] for a, b in val]}
    if not (isinstance(val, list) and all(_numbers(val, d) for d in dims) and dims):
        bad(f"{w}.point", f"{' or '.join(map(str, sorted(dims))) or 'm'} coordinates matching every model", val)
        return None
    return {"name": rn, "point": [float(v) for v in val]}


def _directions(data: dict, dims: set[int], planar_all: bool, limit: int, bad: _Problems) -> tuple[list, int]:
    """``directions`` (vectors or tool / -tool / +x ...) or ``direction_angles_deg`` (planar; a list or {start, stop, count}),
    and their number (a ``count`` above ``limit`` is counted, not made)."""
    directions: list = []
    if "directions" in data and "direction_angles_deg" in data:
        bad("directions", "either directions or direction_angles_deg, not both", "both")
    if "direction_angles_deg" in data:
        a = data["direction_angles_deg"]
        if not planar_all:
            bad("direction_angles_deg", "planar models only (give directions as vectors)", a)
        elif isinstance(a, dict) and set(a) == {"start", "stop", "count"} and _numbers([a["start"], a["stop"]], 2) \
                and isinstance(a["count"], int) and not isinstance(a["count"], bool) and a["count"] >= 1:
            if a["count"] > limit:
                return [], a["count"]
            directions = [_unit(t) for t in np.linspace(a["start"], a["stop"], a["count"])]
        elif isinstance(a, list) and a and all(isinstance(t, (int, float)) and not isinstance(t, bool) for t in a):
            for i, t in enumerate(a):
                if math.isfinite(t):
                    directions.append(_unit(t))
                else:
                    bad(f"direction_angles_deg[{i}]", "a finite angle in degrees", t)
        else:
            bad("direction_angles_deg", "a list of finite angles in degrees or {start, stop, count}", a)
        return directions, len(directions)
    raw = data.get("directions", ["+x"])
    if not isinstance(raw, list) or not raw:
        bad("directions", "a non-empty list of vectors or tool / -tool / +x ...", raw)
        raw = []
    for i, d in enumerate(raw):
        if isinstance(d, str) and d.strip().lower() in _AXES:
            directions.append(d.strip().lower())
        elif isinstance(d, list) and all(_numbers(d, k) for k in dims) and dims and 1e-12 < math.hypot(*d) < 1e150:
            directions.append([float(v) for v in d])
        else:
            bad(f"directions[{i}]", f"a non-zero vector of {' or '.join(map(str, sorted(dims))) or 'm'} finite components (length "
                                    f"below 1e150), or tool / -tool", d)
    return directions, len(directions)


def _unit(angle_deg) -> list[float]:
    """The planar unit vector at an angle in degrees (rounded to 15 decimals, so that 90 deg is [0, 1])."""
    return [round(math.cos(math.radians(angle_deg)), 15), round(math.sin(math.radians(angle_deg)), 15)]


# ----------------------------------------------------------------------------- materials and numbers


def _materials(data: dict, bad: _Problems) -> list:
    """The workpiece masses (kg, soft, hard or wall; default soft)."""
    materials = data.get("materials", ["soft"])
    if not isinstance(materials, list) or not materials:
        bad("materials", "a non-empty list of masses in kg, soft, hard or wall", materials)
        materials = []
    for i, mat in enumerate(materials):
        try:
            if isinstance(mat, bool):
                raise ImpulsekitError("not a mass")
            workpiece_inverse_mass(mat)
        except ImpulsekitError as exc:
            bad(f"materials[{i}]", "a positive mass in kg, soft, hard or wall", str(exc).split(": ", 1)[-1] if isinstance(mat, str) else mat)
    return materials


def _numbers_section(data: dict, bad: _Problems) -> tuple[list, float, dict[str, int]]:
    """The speeds (m/s), the restitution coefficient, and starts, warm_starts and chunk."""
    speeds = data.get("speeds", [0.6])
    if not (isinstance(speeds, list) and speeds and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0
                                                        for v in speeds)):
        bad("speeds", "a non-empty list of speeds >= 0, m/s", speeds)
        speeds = []
    e = data.get("restitution", 0.0)
    if not (isinstance(e, (int, float)) and not isinstance(e, bool) and 0 <= e <= 1):
        bad("restitution", "a coefficient in [0, 1]", e)
        e = 0.0
    ints = {}
    for k, default, lo in (("starts", 16, 1), ("warm_starts", 4, 0), ("chunk", DEFAULT_CHUNK, 1)):
        v = data.get(k, default)
        if not (isinstance(v, int) and not isinstance(v, bool) and v >= lo):
            bad(k, f"an integer >= {lo}", v)
            v = default
        elif k == "starts" and v > sizes.MAX_STARTS and not sizes.lifted():
            bad(k, f"at most {sizes.MAX_STARTS:,} starts, an IPOPT solve each (set {sizes.ENV}=1 to go further on purpose)", v)
            v = default
        ints[k] = v
    return speeds, e, ints


def _numbers(v, n: int) -> bool:
    return isinstance(v, list) and len(v) == n and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)
