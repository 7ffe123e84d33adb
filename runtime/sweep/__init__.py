"""Batch posture optimisations from a sweep file: models x regions x directions x materials x speeds.

A sweep file (TOML, see ``examples/sweep.toml``) lists the axes; every combination is a
*case*, named by a key hashed from everything its answer depends on (the case's parameters
and the model's spec hash). :func:`run_sweep` runs the cases in parallel -- local processes
by default, a Dask cluster when given a scheduler address -- and appends one JSON line per
finished case to the results file, flushed as it arrives. Running the same sweep again skips
every case whose key is already in the file, so an interrupted sweep resumes where it
stopped; a case whose parameters changed gets a new key and runs again. A CSV table of all
results is written at the end.

Neighbouring cases (same model and constraint structure, consecutive directions and
materials) go to a worker together as a *chunk* of fixed size, solved in order: the first
case of a chunk from ``starts`` Halton seeds, each following one from the distinct local
optima of the case before plus ``warm_starts`` fresh seeds. Chunks do not depend on the
number of workers, so the answers do not either.
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import math
import os
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from impulsekit.core.errors import (
    ImpulsekitError,
    Problem,
    SweepError,  # noqa: F401  (re-exported)
)

log = logging.getLogger(__name__)

DEFAULT_CHUNK = 25


# ----------------------------------------------------------------------------- the sweep file


@dataclass
class Sweep:
    """A validated sweep: plain data (every case is a JSON-able dict)."""

    name: str
    source: Path
    output: Path
    models: list[dict]
    regions: list[dict]
    directions: list
    materials: list
    speeds: list[float]
    restitution: float
    starts: int
    warm_starts: int
    chunk: int
    spec_hash: dict[str, str] = field(default_factory=dict)

    def cases(self) -> list[dict]:
        """Every case, neighbours next to each other: model, region, then direction, then material, then speed."""
        out = []
        for mdl in self.models:
            for reg in self.regions:
                for d in self.directions:
                    for mat in self.materials:
                        for v in self.speeds:
                            case = {
                                "model": mdl["name"], "limits": mdl.get("limits"), "tool_angle": mdl.get("tool_angle"),
                                "internal": mdl.get("internal", []), "region": reg, "direction": d, "material": mat, "speed": v,
                                "restitution": self.restitution, "starts": self.starts, "warm_starts": self.warm_starts,
                                "spec_sha256": self.spec_hash.get(mdl["name"], ""), "model_path": mdl["path"],
                            }
                            case["key"] = case_key(case)
                            out.append(case)
        return out


def case_key(case: dict) -> str:
    body = {k: v for k, v in case.items() if k not in ("key", "model_path", "warm_starts")}
    return hashlib.sha256(json.dumps(body, sort_keys=True, default=str).encode()).hexdigest()[:20]


def load_sweep(path: str | os.PathLike) -> Sweep:
    """Read and validate a sweep file; every problem at once in a :class:`SweepError`."""
    from impulsekit.model import load, workpiece_inverse_mass
    from impulsekit.optimize import joint_index

    path = Path(path)
    src = str(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SweepError([Problem(src, "file", "an existing sweep file", "no such file")]) from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepError([Problem(src, "file", "valid TOML", str(exc))]) from None
    probs: list[Problem] = []

    def bad(fieldname: str, expected: str, got) -> None:
        probs.append(Problem(src, fieldname, expected, repr(got) if not isinstance(got, str) else got))

    known = {"name", "output", "models", "model", "region", "directions", "direction_angles_deg", "materials", "speeds", "restitution",
             "starts", "warm_starts", "chunk"}
    for k in data:
        if k not in known:
            bad(k, f"one of the sweep fields ({', '.join(sorted(known))})", f"unknown field {k!r}")
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not name:
        bad("name", "a non-empty string", name)
        name = path.stem
    out = data.get("output", f"{path.stem}.jsonl")
    if not isinstance(out, str) or not out:
        bad("output", "a results file path (JSON lines)", out)
        out = f"{path.stem}.jsonl"
    output = (path.parent / out) if not Path(out).is_absolute() else Path(out)

    # models
    models: list[dict] = []
    loaded = {}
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
    for where, m in raw_models:
        if not isinstance(m, dict) or not isinstance(m.get("name"), str):
            bad(f"{where}.name", "a model name or generated/<model>/ path", m)
            continue
        for k in m:
            if k not in ("name", "limits", "tool_angle", "internal"):
                bad(f"{where}.{k}", "name, limits, tool_angle or internal", f"unknown field {k!r}")
        try:
            model = loaded.get(m["name"]) or load(m["name"])
        except ImpulsekitError as exc:
            bad(f"{where}.name", "a bundled model or a generated/<model>/ directory", str(exc))
            continue
        loaded[m["name"]] = model
        entry: dict = {"name": m["name"], "path": str(model.path.resolve()), "task_dim": model.task_dim, "planar": model.planar}
        if "limits" in m:
            lim = m["limits"]
            if not isinstance(lim, dict):
                bad(f"{where}.limits", "a table JOINT = [LO, HI]", lim)
            else:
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
                entry["limits"] = ok
        if "tool_angle" in m:
            ta = m["tool_angle"]
            if not model.planar:
                bad(f"{where}.tool_angle", "a planar model (tool angle bounds)", f"{model.name} is spatial")
            elif not (_numbers(ta, 2) and ta[0] <= ta[1] and ta[1] - ta[0] < 2 * math.pi):
                bad(f"{where}.tool_angle", "[LO, HI] in rad with LO <= HI < LO + 2 pi", ta)
            else:
                entry["tool_angle"] = [float(ta[0]), float(ta[1])]
        if "internal" in m:
            items = m["internal"]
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
            entry["internal"] = ok_items
        models.append(entry)
    dims = {m["task_dim"] for m in models}
    planar_all = bool(models) and all(m["planar"] for m in models)

    # regions
    regions: list[dict] = []
    raw_regions = data.get("region", [])
    if not isinstance(raw_regions, list):
        bad("region", "[[region]] tables", raw_regions)
        raw_regions = []
    names = set()
    for i, r in enumerate(raw_regions):
        w = f"region[{i}]"
        if not isinstance(r, dict):
            bad(w, "a table with a name and one of box, polygon, point", r)
            continue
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
            continue
        kind = kinds[0]
        val = r[kind]
        if kind == "box":
            okn = _numbers(val, 4) or _numbers(val, 6)
            if not okn or any(not val[2 * k] < val[2 * k + 1] for k in range(len(val) // 2)):
                bad(f"{w}.box", "[XMIN, XMAX, YMIN, YMAX] (or with ZMIN, ZMAX) with each min < max", val)
                continue
            if len(val) == 6 and 2 in dims:
                bad(f"{w}.box", "4 numbers for a planar model", val)
                continue
            regions.append({"name": rn, "box": [float(v) for v in val]})
        elif kind == "polygon":
            if not planar_all:
                bad(f"{w}.polygon", "planar models only (a spatial region is a box)", val)
                continue
            if not (isinstance(val, list) and len(val) >= 3 and all(_numbers(p, 2) for p in val)):
                bad(f"{w}.polygon", "at least 3 vertices [[X, Y], ...]", val)
                continue
            try:
                from impulsekit.optimize import Polytope

                Polytope.from_vertices(val)
            except ImpulsekitError as exc:
                bad(f"{w}.polygon", "the vertices of a convex polygon in order", str(exc).split(": ", 1)[-1])
                continue
            regions.append({"name": rn, "polygon": [[float(a), float(b)] for a, b in val]})
        else:
            if not (isinstance(val, list) and all(_numbers(val, d) for d in dims) and dims):
                bad(f"{w}.point", f"{' or '.join(map(str, sorted(dims))) or 'm'} coordinates matching every model", val)
                continue
            regions.append({"name": rn, "point": [float(v) for v in val]})
    if not raw_regions:
        regions.append({"name": "anywhere"})

    # directions
    directions: list = []
    if "directions" in data and "direction_angles_deg" in data:
        bad("directions", "either directions or direction_angles_deg, not both", "both")
    if "direction_angles_deg" in data:
        a = data["direction_angles_deg"]
        if not planar_all:
            bad("direction_angles_deg", "planar models only (give directions as vectors)", a)
        elif isinstance(a, dict) and set(a) == {"start", "stop", "count"} and _numbers([a["start"], a["stop"]], 2) \
                and isinstance(a["count"], int) and a["count"] >= 1:
            angles = np.linspace(a["start"], a["stop"], a["count"])
            directions = [[round(math.cos(math.radians(t)), 15), round(math.sin(math.radians(t)), 15)] for t in angles]
        elif isinstance(a, list) and a and all(isinstance(t, (int, float)) and not isinstance(t, bool) for t in a):
            directions = [[round(math.cos(math.radians(t)), 15), round(math.sin(math.radians(t)), 15)] for t in a]
        else:
            bad("direction_angles_deg", "a list of angles or {start, stop, count}", a)
    else:
        raw = data.get("directions", ["+x"])
        if not isinstance(raw, list) or not raw:
            bad("directions", "a non-empty list of vectors or tool / -tool / +x ...", raw)
            raw = []
        for i, d in enumerate(raw):
            if isinstance(d, str) and d.strip().lower() in ("tool", "+tool", "-tool", "+x", "-x", "x", "+y", "-y", "y", "+z", "-z", "z"):
                directions.append(d.strip().lower())
            elif isinstance(d, list) and all(_numbers(d, k) for k in dims) and dims and math.hypot(*d) > 1e-12:
                directions.append([float(v) for v in d])
            else:
                bad(f"directions[{i}]", f"a non-zero vector of {' or '.join(map(str, sorted(dims))) or 'm'} components, or tool / -tool", d)

    # materials, speeds, numbers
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
        ints[k] = v
    if probs:
        raise SweepError(probs)
    hashes = {m["name"]: loaded[m["name"]].manifest.get("spec_sha256", "") for m in models}
    return Sweep(name, path, output, models, regions, directions, materials, [float(v) for v in speeds], float(e), ints["starts"],
                 ints["warm_starts"], ints["chunk"], hashes)


def _numbers(v, n: int) -> bool:
    return isinstance(v, list) and len(v) == n and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)


# ----------------------------------------------------------------------------- the worker side

_MODELS: dict[str, object] = {}
_OPTIMIZERS: dict[str, object] = {}


def _optimizer(where: str):
    from impulsekit.model import load
    from impulsekit.optimize import PostureOptimizer

    if where not in _OPTIMIZERS:
        _MODELS[where] = load(where)
        _OPTIMIZERS[where] = PostureOptimizer(_MODELS[where])
    return _OPTIMIZERS[where]


def case_constraints(case: dict):
    from impulsekit.optimize import Box, Constraints, InternalBound, Point, Polytope

    reg = case["region"]
    region = None
    if "box" in reg:
        b = reg["box"]
        region = Box(tuple(b[0::2]), tuple(b[1::2]))
    elif "polygon" in reg:
        region = Polytope.from_vertices(reg["polygon"])
    elif "point" in reg:
        region = Point(tuple(reg["point"]))
    internal = tuple(InternalBound(it["joint"], force=it.get("force"), moment=it.get("moment")) for it in case.get("internal") or [])
    ta = case.get("tool_angle")
    return Constraints(limits=case.get("limits") or None, region=region, tool_angle=tuple(ta) if ta else None, internal=internal)


def run_case(case: dict, initial=None) -> dict:
    """One case; ``initial``: postures to start from (warm), then ``warm_starts`` fresh seeds instead of ``starts``."""
    opt = _optimizer(case.get("model_path") or case["model"])
    warm = initial is not None and len(initial) > 0
    starts = case["warm_starts"] if warm else case["starts"]
    res = opt.solve(case_constraints(case), direction=case["direction"], speed=case["speed"], workpiece_mass=case["material"],
                    restitution=case["restitution"], starts=starts, initial=initial if warm else None)
    d = res.to_dict()
    d["warm_started"] = bool(warm)
    return d


def _signature(case: dict) -> tuple:
    """Cases with the same signature share a constraint structure: one's optima are good starts for the next."""
    d = case["direction"]
    return (case["model"], json.dumps(case["region"], sort_keys=True), json.dumps(case.get("internal")), json.dumps(case.get("limits"), sort_keys=True),
            json.dumps(case.get("tool_angle")), isinstance(d, str) and "tool" in d)


def run_chunk(cases: list[dict]) -> list[dict]:
    """Solve neighbouring cases in order, each warm-started from the local optima of the one before."""
    out = []
    prev_sig, prev_optima = None, None
    for case in cases:
        sig = _signature(case)
        initial = prev_optima if sig == prev_sig else None
        t0 = time.perf_counter()
        try:
            res = run_case(case, initial)
        except ImpulsekitError as exc:  # a case the file could not rule out (e.g. a region of the wrong dimension for this model)
            res = {"status": "error", "success": False, "message": str(exc), "impulse": None}
        res["wall_seconds"] = time.perf_counter() - t0
        out.append({"key": case["key"], "case": case, "result": res})
        optima = [o["q"] for o in res.get("local_optima") or []][:4]
        prev_sig, prev_optima = sig, (np.asarray(optima) if optima else None)
    return out


# ----------------------------------------------------------------------------- running


@dataclass
class SweepSummary:
    name: str
    total: int
    skipped: int
    ran: int
    statuses: dict[str, int]
    seconds: float
    jsonl: Path
    csv: Path

    def by_status_text(self) -> str:
        return ", ".join(f"{k} {v}" for k, v in sorted(self.statuses.items())) or "nothing run"

    def to_dict(self) -> dict:
        return {"name": self.name, "total": self.total, "skipped": self.skipped, "ran": self.ran, "statuses": self.statuses,
                "seconds": self.seconds, "results": str(self.jsonl), "table": str(self.csv)}


def read_results(path: Path) -> dict[str, dict]:
    """The finished cases in a results file, by key (a torn last line is ignored)."""
    done: dict[str, dict] = {}
    if not path.exists():
        return done
    with open(path) as fh:
        for line in fh:
            if not line.endswith("\n"):
                break
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(rec, dict) and "key" in rec and "result" in rec:
                done[rec["key"]] = rec
    return done


def _repair_tail(path: Path) -> None:
    """Cut a line torn by an interruption, so that appending starts on a fresh line."""
    if not path.exists() or path.stat().st_size == 0:
        return
    with open(path, "rb+") as fh:
        fh.seek(0, os.SEEK_END)
        size = fh.tell()
        fh.seek(max(0, size - 1))
        if fh.read(1) == b"\n":
            return
        data = path.read_bytes()
        cut = data.rfind(b"\n") + 1
        fh.truncate(cut)
        log.warning("%s: dropped a torn last line (%d bytes) left by an interrupted sweep", path, size - cut)


def chunks(cases: list[dict], size: int) -> list[list[dict]]:
    """Runs of neighbouring cases (same model and region), at most ``size`` long."""
    out: list[list[dict]] = []
    for c in cases:
        if out and len(out[-1]) < size and out[-1][-1]["model"] == c["model"] and out[-1][-1]["region"] == c["region"]:
            out[-1].append(c)
        else:
            out.append([c])
    return out


def run_sweep(
    sweep: Sweep,
    out: str | os.PathLike | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    restart: bool = False,
    progress: Callable[..., None] | None = None,
) -> SweepSummary:
    """Run the cases of ``sweep`` not yet in the results file ``out`` (default ``sweep.output``).

    ``workers``: local processes (default one per core; 1 runs in this process). ``scheduler``:
    a Dask scheduler address (``tcp://...``); the cases then run on that cluster.
    """
    t0 = time.perf_counter()
    path = Path(out) if out is not None else sweep.output
    path.parent.mkdir(parents=True, exist_ok=True)
    if restart and path.exists():
        path.unlink()
    _repair_tail(path)
    done = read_results(path)
    cases = sweep.cases()
    todo = [c for c in cases if c["key"] not in done]
    skipped = len(cases) - len(todo)
    log.info("sweep %s: %d cases, %d done before, %d to run", sweep.name, len(cases), skipped, len(todo))
    statuses: dict[str, int] = {}
    progress = progress or (lambda *a: None)
    n_done = 0
    with open(path, "a") as fh:

        def take(records: list[dict]) -> None:
            nonlocal n_done
            for rec in records:
                fh.write(json.dumps(_jsonable(rec)) + "\n")
                st = rec["result"].get("status", "?")
                statuses[st] = statuses.get(st, 0) + 1
            fh.flush()
            n_done += len(records)
            progress(n_done, len(todo), time.perf_counter() - t0)

        progress(0, len(todo), 0.0)
        work = chunks(todo, sweep.chunk)
        if not work:
            pass
        elif scheduler:
            _run_dask(work, scheduler, take)
        else:
            nproc = workers or os.cpu_count() or 1
            if nproc == 1 or len(work) == 1:
                for ch in work:
                    take(run_chunk(ch))
            else:
                _run_processes(work, min(nproc, len(work)), take)
        os.fsync(fh.fileno())
    table = path.with_suffix(".csv")
    write_table(sweep, path, table)
    return SweepSummary(sweep.name, len(cases), skipped, n_done, statuses, time.perf_counter() - t0, path, table)


def _run_processes(work: list[list[dict]], nproc: int, take) -> None:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    # spawn: a clean interpreter per worker (no state forked from the caller's threads)
    ex = ProcessPoolExecutor(max_workers=nproc, mp_context=multiprocessing.get_context("spawn"))
    try:
        pending = {ex.submit(run_chunk, ch) for ch in work}
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                take(f.result())
    except BaseException:
        ex.shutdown(wait=False, cancel_futures=True)
        raise
    ex.shutdown(wait=True)


def _run_dask(work: list[list[dict]], scheduler: str, take) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ImpulsekitError("--scheduler: running on a Dask cluster needs dask.distributed (pip install \"dask[distributed]\")") from None
    try:
        client = Client(scheduler, timeout="20s")
    except OSError as exc:
        raise ImpulsekitError(f"--scheduler: cannot reach a Dask scheduler at {scheduler} ({exc})") from None
    try:
        futures = client.map(run_chunk, work, pure=False)
        try:
            for fut in as_completed(futures):
                take(fut.result())
        except BaseException:
            client.cancel(futures)
            raise
    finally:
        client.close()


def _jsonable(x):
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else "-inf" if x < 0 else "nan"
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return _jsonable(x.item())
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    return x


def write_table(sweep: Sweep, results: Path, table: Path) -> None:
    """One CSV row per case of the sweep (in case order) that has a result."""
    recs = read_results(results)
    tmp = table.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["key", "model", "region", "direction", "material", "speed", "status", "success", "impulse_Ns", "joints", "contact_point",
                    "iterations", "seconds", "warm_started"])
        for c in sweep.cases():
            rec = recs.get(c["key"])
            if rec is None:
                continue
            r = rec["result"]
            w.writerow([c["key"], c["model"], c["region"]["name"], json.dumps(c["direction"]), c["material"], c["speed"], r.get("status"),
                        int(bool(r.get("success"))), "" if r.get("impulse") is None else r["impulse"],
                        "" if not r.get("joints") else json.dumps(r["joints"]), "" if not r.get("contact_point") else json.dumps(r["contact_point"]),
                        r.get("iterations", ""), f"{r.get('seconds', 0.0):.4f}", int(bool(r.get("warm_started")))])
    os.replace(tmp, table)
