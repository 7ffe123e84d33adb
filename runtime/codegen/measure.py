"""What an export states of its own C, measured by compiling it with the host compiler at export.

Two measurements, each written into the header as comment lines (the code is the same with or
without them, so the package is rendered, measured, then rendered again with the notes):

- **single-precision error** (``--precision float``): the float package is built as a shared
  library and every function is called on seeded random inputs (postures uniform within the joint
  limits, a closed chain's assembled by Newton near its reference; directions, speeds,
  restitutions, workpiece masses and loads as :func:`random_inputs` draws them), against casadi's
  virtual machine in double on the same inputs (already rounded to float, so the figure is the
  arithmetic's, not the inputs'). The error of an output is ``max |f - d| / max |d|`` over the
  output's elements (with a floor on ``max |d|``, :data:`FLOOR`, for outputs that are exactly 0 at a
  case); the header states its maximum over :data:`SAMPLES` cases and a tolerance
  :data:`TOLERANCE_FACTOR` times larger;
- **footprint** (``--measure``): each unit compiled alone with ``-fstack-usage`` and
  ``-ffunction-sections``; an entry point's stack is the sum of the frames on its call path (its
  typed wrapper, casadi's entry and body; an upper bound when gcc inlined them), its ``.text`` the
  sizes of the sections of those functions and casadi's helpers in the unit.

The figures hold for the named compiler and flags on the host; a cross compiler's differ.
"""

from __future__ import annotations

import ctypes
import math
import os
import random
import re
import shlex
import shutil
import struct
import subprocess
import tempfile
from dataclasses import replace
from pathlib import Path

import casadi as ca

from impulsekit.codegen.plan import ExportPlan
from impulsekit.core.errors import CompileError

SAMPLES = 200
"""Random cases per function for the single-precision error."""
SEED = 20240531
"""The seed of the export's random cases (a test draws others)."""
TOLERANCE_FACTOR = 10.0
"""The stated tolerance is this many times the measured maximum, rounded up to one significant digit."""
MEASURE_FLAGS = ("-O2", "-std=c99", "-fno-math-errno")
"""The flags the measurements compile with (the Makefile's default plus -fno-math-errno)."""


def _host_compiler() -> list[str] | None:
    """The host's C compiler: ``$CC`` (split as a shell would), else ``cc``, ``gcc`` or ``clang`` on the PATH; None if none."""
    cc = os.environ.get("CC")
    if cc:
        return shlex.split(cc)
    for name in ("cc", "gcc", "clang"):
        if shutil.which(name):
            return [name]
    return None


def _compiler_name(cc: list[str]) -> str:
    """The first line of ``cc --version``, or the command when it says nothing."""
    try:
        out = subprocess.run([*cc, "--version"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        out = ""
    return (out.splitlines() or [" ".join(cc)])[0].strip()


def _run(cmd: list[str], cwd: Path, what: str) -> None:
    try:
        proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    except OSError as exc:
        raise CompileError(f"{what}: cannot run {cmd[0]} ({exc.strerror or exc})", cmd, None, "") from None
    if proc.returncode != 0:
        raise CompileError(f"{what}: {cmd[0]} exited with status {proc.returncode}", cmd, proc.returncode, proc.stderr or proc.stdout)


def _to_float(x: float) -> float:
    """``x`` rounded to the nearest float (IEEE single)."""
    return struct.unpack("f", struct.pack("f", x))[0]


def _round_up(x: float) -> float:
    """``x`` rounded up to one significant digit (``3.2e-7`` -> ``4e-7``); 0 stays 0."""
    if x <= 0 or not math.isfinite(x):
        return x
    e = math.floor(math.log10(x))
    return math.ceil(x / 10**e - 1e-9) * 10**e


# ----------------------------------------------------------------------------- random cases


def _postures(plan: ExportPlan, closure: ca.Function | None, rng: random.Random, count: int) -> list[list[float]]:
    if not plan.closed:
        out = []
        for _ in range(count):
            q = []
            for (lo, hi), kind in zip(plan.limits, plan.joint_types):
                wide = math.pi if kind == "revolute" else 1.0
                lo, hi = (lo if math.isfinite(lo) else -wide), (hi if math.isfinite(hi) else wide)
                q.append(rng.uniform(lo, hi))
            out.append(q)
        return out
    ref = list(plan.example_posture)  # a closed chain's assembled reference
    ind = [plan.joints.index(j) for j in plan.independent]
    dep = [i for i in range(len(plan.joints)) if i not in ind]
    out = []
    while len(out) < count:
        q = list(ref)
        for i in ind:
            q[i] += rng.uniform(-0.15, 0.15)
        for _ in range(30):  # Newton (least squares) on the dependent joints
            r = closure(joints=ca.DM(q))
            res, jac = r["residual"], r["jacobian"][:, dep]
            if float(ca.norm_inf(res)) < 1e-13:
                break
            step = ca.solve(jac.T @ jac, jac.T @ res)
            for k, i in enumerate(dep):
                q[i] -= float(step[k])
        else:
            continue
        if all(math.isfinite(x) for x in q):
            out.append(q)
    return out


def random_inputs(plan: ExportPlan, closure: ca.Function | None, seed: int = SEED, count: int = SAMPLES) -> list[dict[str, list[float]]]:
    """Seeded random inputs for every input name a function may take (plain floats, column-major).

    Parameters
    ----------
    plan : ExportPlan
        The export plan (limits, joints, task dimension; a closed chain's reference).
    closure : casadi.Function or None
        A closed chain's ``closure`` function (residual and Jacobian), to assemble postures.
    seed : int, optional
        The seed.
    count : int, optional
        The number of cases.

    Returns
    -------
    list of dict
        One case per element: ``q``/``joints`` a posture within the limits; ``direction`` a random
        direction of length 0.5..2; ``speed`` 0.05..2 m/s; ``restitution`` 0..1;
        ``workpiece_inverse_mass`` 0 (a rigid wall) or 0.1..4 per kg, half each; ``velocity``,
        ``qd``, ``qdd`` standard normal, ``object_velocity`` 0.1 of it, ``tau`` 5 of it;
        ``cutting_force`` 0..50 N.
    """
    rng = random.Random(seed)
    m, na = plan.task_dim, len(plan.independent)
    cases = []
    for q in _postures(plan, closure, rng, count):
        d = [rng.gauss(0, 1) for _ in range(m)]
        scale = rng.uniform(0.5, 2.0) / math.sqrt(sum(x * x for x in d))
        cases.append({
            "q": [q[plan.joints.index(j)] for j in plan.independent] if not plan.closed else q, "joints": q,
            "direction": [x * scale for x in d], "speed": [rng.uniform(0.05, 2.0)], "restitution": [rng.uniform(0, 1)],
            "workpiece_inverse_mass": [0.0 if rng.random() < 0.5 else rng.uniform(0.1, 4.0)],
            "velocity": [rng.gauss(0, 1) for _ in range(m)], "object_velocity": [0.1 * rng.gauss(0, 1) for _ in range(m)],
            "qd": [rng.gauss(0, 1) for _ in range(na)], "qdd": [rng.gauss(0, 1) for _ in range(na)],
            "tau": [5 * rng.gauss(0, 1) for _ in range(na)], "cutting_force": [rng.uniform(0, 50)],
        })  # fmt: skip
    return cases


# ----------------------------------------------------------------------------- the float error


def _build_shared(files: dict[str, str], sources: list[str], where: Path, cc: list[str], name: str) -> Path:
    """Write ``files`` into ``where`` and compile ``sources`` into the shared library ``where/name``.

    The units are compiled in parallel (one process per CPU), as ``make -j`` would, then linked.
    """
    for fname, text in files.items():
        (where / fname).write_text(text)
    jobs = max(1, min(len(sources), os.cpu_count() or 1))
    pending, running = list(sources), []
    try:
        while pending or running:
            while pending and len(running) < jobs:
                src = pending.pop(0)
                cmd = [*cc, *MEASURE_FLAGS, "-fPIC", "-c", src, "-o", src[:-2] + ".o"]
                try:
                    running.append((cmd, subprocess.Popen(cmd, cwd=where, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)))
                except OSError as exc:
                    raise CompileError(f"measuring the C package: cannot run {cc[0]} ({exc.strerror or exc})", cmd, None, "") from None
            cmd, proc = running.pop(0)
            out, err = proc.communicate()
            if proc.returncode != 0:
                raise CompileError(f"measuring the C package: {cmd[0]} exited with status {proc.returncode}", cmd, proc.returncode, err or out)
    finally:
        for _, proc in running:
            proc.kill()
            proc.wait()
    objects = [src[:-2] + ".o" for src in sources]
    _run([*cc, *MEASURE_FLAGS, "-shared", "-o", name, *objects, "-lm"], where, f"measuring the C package in {where}")
    return where / name


def _call_casadi(lib: ctypes.CDLL, entry: dict, case: dict[str, list[float]], real=ctypes.c_float) -> dict[str, list[float]]:
    """Call ``entry``'s ``<symbol>_casadi`` (casadi's calling convention) in ``lib`` on ``case``; outputs as lists."""
    ptr = ctypes.POINTER(real)
    args = (ptr * max(1, entry["sz_arg"]))()
    keep = []
    for k, a in enumerate(entry["inputs"]):
        v = (real * (a["shape"][0] * a["shape"][1]))(*case[a["name"]])
        keep.append(v)
        args[k] = ctypes.cast(v, ptr)
    res = (ptr * max(1, entry["sz_res"]))()
    outs = {}
    for k, a in enumerate(entry["outputs"]):
        v = (real * (a["shape"][0] * a["shape"][1]))()
        outs[a["name"]] = v
        res[k] = ctypes.cast(v, ptr)
    work = (real * max(1, entry["work"]))()
    fn = getattr(lib, entry["casadi_symbol"])
    fn.restype = ctypes.c_int
    rc = fn(args, res, None, work, 0)
    if rc != 0:
        raise CompileError(f"measuring {entry['symbol']}: it returned {rc}", [], None, "")
    return {k: list(v) for k, v in outs.items()}


FLOOR = 1e-3
"""An output whose magnitude at a case is below this fraction of its median magnitude over the cases
(an output that is exactly 0 there, computed as 1e-17 in double and 1e-7 in float) is compared
relative to that floor instead of to itself."""


def relative_error(got: list[float], want: list[float], typical: float = 0.0) -> float:
    """``max |got - want| / max(max |want|, FLOOR * typical)``; 0 when equal or ``want`` is not finite.

    Parameters
    ----------
    got, want : list of float
        The output (float build) and the reference (double), column-major.
    typical : float, optional
        The output's median magnitude over the cases (:data:`FLOOR`).

    Returns
    -------
    float
        The relative error (inf when ``got`` is not finite or the scale is 0 and they differ).
    """
    if not all(math.isfinite(x) for x in want):
        return 0.0  # a non-finite reference (a singular rigid wall): nothing to compare
    scale = max(max((abs(x) for x in want), default=0.0), FLOOR * typical)
    diff = max((abs(g - w) if math.isfinite(g) else math.inf for g, w in zip(got, want)), default=0.0)
    if diff == 0.0:
        return 0.0
    return diff / scale if scale > 0 else math.inf


NEAR_SINGULAR = "near_singular"
"""The key under ``impulse`` of :func:`float_errors` for the impulse's error at the tenth of the cases
with the smallest mobility: (``"relative"``, error there, error elsewhere, their largest mobility x total mass)."""

ZERO = 1e-12
"""An output whose median magnitude over the cases is below this is 0 in exact arithmetic (what double
computes is rounding): its error is stated as absolute, ``max |f - d|``, in its unit."""


def _median(values: list[float]) -> float:
    """The median of finite ``values`` (0 when there are none)."""
    v = sorted(x for x in values if math.isfinite(x))
    return v[len(v) // 2] if v else 0.0


def float_errors(plan: ExportPlan, files: dict[str, str], cc: list[str], closure: ca.Function | None, seed: int = SEED,
                 count: int = SAMPLES) -> dict[str, dict[str, tuple[str, float]]]:  # fmt: skip
    """The float package's maximum relative error against double, by function and output.

    Parameters
    ----------
    plan : ExportPlan
        A float plan.
    files : dict of str to str
        Its rendered files.
    cc : list of str
        The compiler command.
    closure : casadi.Function or None
        A closed chain's closure function (:func:`random_inputs`).
    seed, count : int, optional
        The random cases.

    Returns
    -------
    dict
        ``{function: {output: (kind, max error)}}``, ``kind`` ``"relative"``, or ``"absolute"`` (in the
        output's unit) for an output that is 0 in exact arithmetic (:data:`ZERO`).
    """
    import json

    info = json.loads(files["export.json"])
    cases = [{k: [_to_float(x) for x in v] for k, v in c.items()} for c in random_inputs(plan, closure, seed, count)]
    with tempfile.TemporaryDirectory(prefix="impulsekit-measure-") as tmp:
        lib = ctypes.CDLL(str(_build_shared(files, info["sources"], Path(tmp), cc, "libmeasure.so")))
        out: dict[str, dict[str, tuple[str, float]]] = {}
        for cf in plan.functions:
            entry = {**info["functions"][cf.name], "symbol": cf.symbol}
            got, want = [], []
            for case in cases:
                got.append(_call_casadi(lib, entry, case))
                ref = cf.function.call({a.name: ca.DM(case[a.name]).reshape((a.rows, a.cols)) for a in cf.inputs})
                want.append({a.name: [float(x) for x in ca.vec(ref[a.name]).full().ravel()] for a in cf.outputs})
            worst = {}
            for a in cf.outputs:
                typical = _median([max((abs(x) for x in w[a.name]), default=0.0) for w in want])
                if typical < ZERO:  # 0 in exact arithmetic (a revolute joint's moment about its axis): rounding only
                    worst[a.name] = ("absolute", max(relative_error(g[a.name], w[a.name], 1.0 / FLOOR) for g, w in zip(got, want)))
                else:
                    worst[a.name] = ("relative", max(relative_error(g[a.name], w[a.name], typical) for g, w in zip(got, want)))
            if cf.name == "impulse" and {"impulse", "mobility"} <= set(worst):  # how the error grows near a singularity
                typical = _median([abs(w["impulse"][0]) for w in want])
                by = sorted(zip(got, want), key=lambda gw: gw[1]["mobility"][0])
                tenth = max(1, len(by) // 10)
                low = max(relative_error(g["impulse"], w["impulse"], typical) for g, w in by[:tenth])
                rest = max(relative_error(g["impulse"], w["impulse"], typical) for g, w in by[tenth:]) if by[tenth:] else 0.0
                worst[NEAR_SINGULAR] = ("relative", low, rest, by[tenth - 1][1]["mobility"][0] * plan.total_mass)
            out[cf.name] = worst
    return out


# ----------------------------------------------------------------------------- stack and .text

SU_LINE = re.compile(r"^(?P<where>.*):(?P<name>[\w.]+)\t(?P<bytes>\d+)\t(?P<kind>[\w,]+)$")
SECTION = re.compile(r"^\.text\.(?P<name>[\w.]+)\s+(?P<size>\d+)\s", re.M)


def entry_footprint(plan: ExportPlan, files: dict[str, str], cc: list[str]) -> dict[str, tuple[int, str, int]]:
    """Each entry point's stack (bytes, gcc's qualifier) and ``.text`` (bytes), compiled with the host compiler.

    Parameters
    ----------
    plan : ExportPlan
        The export plan.
    files : dict of str to str
        Its rendered files.
    cc : list of str
        The compiler command (gcc or clang: ``-fstack-usage``).

    Returns
    -------
    dict
        ``{function: (stack bytes, "static" | "dynamic" | ..., .text bytes)}``.

    Raises
    ------
    CompileError
        The compiler fails, or ``size`` is not installed.
    """
    size = shutil.which("size")
    if size is None:
        raise CompileError("measuring the C package: no 'size' program (binutils) to read the .text sizes", [], None, "")
    out = {}
    with tempfile.TemporaryDirectory(prefix="impulsekit-footprint-") as tmp:
        where = Path(tmp)
        for fname, text in files.items():
            (where / fname).write_text(text)
        for cf in plan.functions:
            unit = f"{cf.symbol}.c"
            _run([*cc, *MEASURE_FLAGS, "-fstack-usage", "-ffunction-sections", "-c", unit, "-o", f"{cf.symbol}.o"], where, f"measuring {unit}")
            frames = {}
            for ln in (where / f"{cf.symbol}.su").read_text().splitlines():
                m = SU_LINE.match(ln)
                if m:
                    frames[m.group("name")] = (int(m.group("bytes")), m.group("kind"))
            proc = subprocess.run([size, "-A", f"{cf.symbol}.o"], cwd=where, capture_output=True, text=True)
            sections = {m.group("name"): int(m.group("size")) for m in SECTION.finditer(proc.stdout)}
            # gcc names clones of casadi's body <prefix>_casadi_f0.constprop.isra: compare the name before the first '.'
            path = {cf.symbol, cf.casadi_symbol} | {n.split(".")[0] for n in frames if re.fullmatch(r"\w*casadi_f\d+", n.split(".")[0])}
            on_path = [n for n in frames if n.split(".")[0] in path]
            stack = sum(frames[n][0] for n in on_path)
            kinds = sorted({frames[n][1] for n in on_path})
            config = re.compile(r"_(casadi_version|int_size|real_size)$")
            helpers = [n for n in sections if n.split(".")[0] in path or (n.startswith(f"{plan.prefix}_casadi_") and not config.search(n.split(".")[0]))]
            text = sum(sections[n] for n in helpers)
            out[cf.name] = (stack, ",".join(kinds) or "static", text)
    return out


# ----------------------------------------------------------------------------- the notes


def measured_plan(plan: ExportPlan, render, errors: bool, footprint: bool = False, closure: ca.Function | None = None) -> ExportPlan:
    """``plan`` with the measurements as header notes (:attr:`ExportPlan.notes`).

    Parameters
    ----------
    plan : ExportPlan
        The export plan.
    render : callable
        :func:`impulsekit.codegen.package.render`.
    errors : bool
        Measure the single-precision error (a float plan).
    footprint : bool, optional
        Measure each entry point's stack and ``.text``.
    closure : casadi.Function, optional
        A closed chain's ``closure`` function (its random postures are assembled with it).

    Returns
    -------
    ExportPlan
        The plan with notes by function name (and ``""`` for the package).

    Raises
    ------
    CompileError
        No host compiler, or it fails.
    """
    cc = _host_compiler()
    if cc is None:
        raise CompileError("measuring the C package needs a host C compiler: set CC or install cc, gcc or clang", [], None, "")
    files = render(plan)
    compiler = _compiler_name(cc)
    notes: dict[str, list[str]] = {cf.name: [] for cf in plan.functions}
    summary = []
    if errors:
        if plan.closed and closure is None:
            raise CompileError("measuring a closed chain's float error needs its closure function", [], None, "")
        errs = float_errors(plan, files, cc, closure)
        ranked = []
        for name, outs in errs.items():
            for out, (kind, e, *_more) in outs.items():
                if out == NEAR_SINGULAR:
                    continue
                what = "relative" if kind == "relative" else "absolute (0 in exact arithmetic)"
                notes[name].append(f"float: {out} {what} error {e:.2g}, tolerance {_round_up(TOLERANCE_FACTOR * e):.0e} (max over {SAMPLES} random cases)")
                if kind == "relative":
                    ranked.append((e, f"{name}.{out}"))
        ranked.sort(reverse=True)
        near = errs.get("impulse", {}).get(NEAR_SINGULAR)
        if near is not None:
            notes["impulse"].append(
                f"float: impulse error {near[1]:.2g} at the tenth of the cases with the smallest mobility (mobility x total "
                f"mass <= {near[3]:.2g}), {near[2]:.2g} at the others"
            )
        summary += [
            f"Single precision: relative error max|f - d| / max|d| per output against casadi in double, over {SAMPLES} random cases",
            f"(postures within the limits, half of them against a rigid wall; max|d| at least {FLOOR:g} of its median over the",
            "cases, for outputs that are exactly 0 at a case), measured at export with",
            f"{compiler} {' '.join(MEASURE_FLAGS)}. Loses most: " + ", ".join(f"{n} {e:.2g}" for e, n in ranked[:4]) + ";",
            "the impulse's note compares its error at the cases of smallest mobility n^T G I*^-1 G^T n (the",
            "rigid-wall impulse divides by it) with the others.",
        ]
    if footprint:
        for name, (stack, kind, text) in entry_footprint(plan, files, cc).items():
            notes[name].append(f"stack {stack} bytes ({kind}), .text {text} bytes: {compiler} {' '.join(MEASURE_FLAGS)} on the host")
        summary += [f"Stack and .text per entry point measured at export with {compiler} {' '.join(MEASURE_FLAGS)} -fstack-usage -ffunction-sections (the host)."]
    notes[""] = summary
    return replace(plan, notes=notes)

