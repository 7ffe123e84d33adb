"""Export a loaded model as a self-contained C99 package for controllers (casadi + numpy only).

The C is generated from the model's loaded casadi functions by casadi's ``CodeGenerator``:
it is a translation of the same expression graphs the runtime evaluates, never a second
formulation. The package has one documented header, one source file, an example program, a
Makefile (static and shared library) and a README. It depends on libm only, allocates
nothing, keeps no state and writes no global data, so every function is re-entrant and
thread-safe; every external symbol starts with the chosen prefix, so that two models link
into one controller.

The stages run alone, like the rest of the pipeline:

- :func:`plan_export` validates the prefix and the function list and fixes every C name
  and signature (an :class:`ExportPlan`, plain data plus the renamed casadi functions);
- :func:`render` turns a plan into ``{file name: text}``: deterministic, byte-identical for
  the same model, prefix and function list (no time stamps, no paths);
- :func:`write_package` writes the files into a temporary directory and moves it into place
  whole, so a failure leaves nothing half-written;
- :func:`export_c` runs all three.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
from impulsekit.core.errors import (
    ExportError,  # noqa: F401  (re-exported)
    )

log = logging.getLogger(__name__)

EXPORT_FORMAT = 1
EXPORT_JSON = "export.json"
GENERATED_BY = "impulsekit export-c"

ORDER = (
    "impulse",
    "impulse_vector",
    "effective_mass",
    "internal_impulse",
    "inertia",
    "inertia_power",
    "gravity",
    "inverse_dynamics",
    "forward_dynamics",
    "contact_position",
    "contact_jacobian",
    "contact_hessian",
    "contact_orientation",
    "body_positions",
    "closure",
    "joint_kic",
)
"""Header order: what a controller reaches for first. Functions not listed follow, sorted."""

C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int long "
    "register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while "
    "_Bool _Complex _Imaginary bool true false NULL".split()
)
RESERVED_ARGS = frozenset({"arg", "res", "work"})  # local names inside the typed wrappers
RESERVED_FUNCTIONS = frozenset({"joint_name", "spec_sha256", "rt_eval", "rt_key", "rt_n_functions"})
"""Function names whose C symbols the package (or the compiled runtime's batch file) uses itself."""
_IDENT = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
MAX_PREFIX = 48

EXAMPLE_SPEED = 0.6  # m/s, the paper's saw speed (section 4)
EXAMPLE_WORKPIECE_MASS = 0.35  # kg, the paper's soft material


# ----------------------------------------------------------------------------- plan


@dataclass(frozen=True)
class CArg:
    """One input or output of an exported function: dense, column-major, ``rows x cols`` doubles."""

    name: str
    rows: int
    cols: int
    unit: str

    @property
    def size(self) -> int:
        return self.rows * self.cols

    @property
    def scalar(self) -> bool:
        return self.size == 1

    @property
    def shape(self) -> str:
        if self.scalar:
            return "scalar"
        if self.cols == 1:
            return f"[{self.rows}]"
        return f"[{self.rows}x{self.cols}]"


@dataclass(frozen=True)
class CFunction:
    """An exported function: its manifest name, its C names and its casadi function (renamed, dense)."""

    name: str
    symbol: str  # typed API: <prefix>_<name>
    casadi_symbol: str  # casadi calling convention: <prefix>_<name>_casadi
    macro: str  # <PREFIX>_<NAME>
    description: str
    inputs: tuple[CArg, ...]
    outputs: tuple[CArg, ...]
    instructions: int
    function: ca.Function = field(compare=False, repr=False)


@dataclass(frozen=True)
class ExportPlan:
    """Everything :func:`render` needs: validated names, signatures and the model's facts."""

    model: str
    prefix: str
    macro: str
    spec_sha256: str
    tools: dict
    planar: bool
    closed: bool
    joints: tuple[str, ...]
    joint_types: tuple[str, ...]
    independent: tuple[str, ...]
    task_dim: int
    example_posture: tuple[float, ...]
    functions: tuple[CFunction, ...]
    complete: bool  # every function of the manifest is exported

    @property
    def function_names(self) -> list[str]:
        return [f.name for f in self.functions]


def check_prefix(prefix: str) -> str:
    """A symbol prefix must be a C identifier that cannot collide with the C library or casadi."""
    if not isinstance(prefix, str) or not _IDENT.match(prefix):
        raise ExportError(f"--prefix: expected a C identifier (a letter, then letters, digits or _), got {prefix!r}")
    if prefix in C_KEYWORDS:
        raise ExportError(f"--prefix: expected a C identifier that is not a C keyword, got {prefix!r}")
    if prefix.lower().startswith("casadi"):
        raise ExportError(f"--prefix: expected a prefix that does not start with 'casadi' (casadi's own symbols), got {prefix!r}")
    if len(prefix) > MAX_PREFIX:
        raise ExportError(f"--prefix: expected at most {MAX_PREFIX} characters, got {len(prefix)}")
    return prefix


def ordered_functions(names) -> list[str]:
    rank = {n: i for i, n in enumerate(ORDER)}
    return sorted(names, key=lambda n: (rank.get(n, len(ORDER)), n))


def _unit_text(unit) -> str:
    if isinstance(unit, (list, tuple)):
        units = [str(u) for u in unit]
        return units[0] if len(set(units)) == 1 else ", ".join(units)
    return str(unit)


EXAMPLE_FRACTIONS = (0.5, 0.6, 0.4, 0.7, 0.3, 0.8, 0.2)
EXAMPLE_MOBILITY = 0.1
"""The example posture's arm must be well away from a singularity along +x: mobility times total mass >= this."""


def _example_posture(model) -> tuple[float, ...]:
    """The example's posture: a closed chain's assembled reference; else, across the joint ranges, the
    first of :data:`EXAMPLE_FRACTIONS` at which the arm can move along +x (a stretched arm cannot)."""
    mf = model.manifest
    ref = (mf.get("closure") or {}).get("reference")
    if ref is not None and len(ref) == len(mf["joints"]):
        return tuple(float(x) for x in ref)
    ranges = []
    for lo, hi in mf["limits"]:
        lo, hi = float(lo), float(hi)
        ranges.append((lo, hi) if math.isfinite(lo) and math.isfinite(hi) else (-math.pi, math.pi))
    candidates = [tuple(lo + t * (hi - lo) for lo, hi in ranges) for t in EXAMPLE_FRACTIONS]
    f = model.function("effective_mass") if "effective_mass" in model.function_names else None
    if f is None or [f.name_in(i) for i in range(f.n_in())] != ["q", "direction"]:
        return candidates[0]
    n = [1.0] + [0.0] * (int(mf["task_dim"]) - 1)
    total = getattr(model, "total_mass", 1.0)
    for cand in candidates:
        mobility = float(f(q=ca.DM(cand), direction=ca.DM(n))["mobility"])
        if math.isfinite(mobility) and mobility * total >= EXAMPLE_MOBILITY:
            return cand
    return candidates[0]


def plan_export(model, prefix: str | None = None, functions=None) -> ExportPlan:
    """Validate the export request and fix every C name and signature.

    Parameters
    ----------
    model
        A loaded :class:`impulsekit.model.Model`.
    prefix
        Prefix of every external symbol (default: the model's name).
    functions
        Names of the functions to export (default: every function in the manifest).
    """
    mf = model.manifest
    prefix = check_prefix(model.name if prefix is None else prefix)
    available = ordered_functions(mf["functions"])
    if functions is None:
        chosen = available
    else:
        wanted = []
        for name in functions:
            if name not in wanted:
                wanted.append(name)
        unknown = [n for n in wanted if n not in mf["functions"]]
        if unknown:
            raise ExportError(
                f"--functions: expected names from the manifest of {model.name} ({', '.join(available)}), got {', '.join(map(repr, unknown))}"
            )
        if not wanted:
            raise ExportError("--functions: expected at least one function name, got none")
        chosen = ordered_functions(wanted)
    macro = prefix.upper()
    cfuncs = []
    symbols: dict[str, str] = {}
    for name in chosen:
        entry = mf["functions"][name]
        f = model.function(name)
        ins, outs = [], []
        for k, spec in enumerate(entry["inputs"]):
            r, c = f.size_in(k)
            ins.append(CArg(f.name_in(k), r, c, _unit_text(spec.get("unit", ""))))
        for k, spec in enumerate(entry["outputs"]):
            r, c = f.size_out(k)
            outs.append(CArg(f.name_out(k), r, c, _unit_text(spec.get("unit", ""))))
        if not _IDENT.match(name) or name in RESERVED_FUNCTIONS or name.startswith("casadi"):
            raise ExportError(f"{model.path}: functions.{name}: expected a function name that is a C identifier and not one of "
                              f"{', '.join(sorted(RESERVED_FUNCTIONS))} or casadi*, got {name!r}")  # fmt: skip
        names = [a.name for a in ins + outs]
        bad = [n for n in names if not _IDENT.match(n) or n in C_KEYWORDS or n in RESERVED_ARGS]
        if bad or len(set(names)) != len(names):
            raise ExportError(f"{model.path}: functions.{name}: expected distinct C identifiers as argument names, got {names}")
        symbol = f"{prefix}_{name}"
        for s in (symbol, f"{symbol}_casadi", f"{symbol}_work_size"):
            if s in symbols:
                raise ExportError(f"--prefix {prefix}: C symbol {s} of {name} collides with one of {symbols[s]}")
            symbols[s] = name
        # dense outputs: a controller gets full column-major arrays, as the runtime returns them
        sx_in = f.sx_in()
        g = ca.Function(
            f"{symbol}_casadi", sx_in, [ca.densify(y) for y in f.call(sx_in)],
            [a.name for a in ins], [a.name for a in outs], {"cse": True},
        )  # fmt: skip
        cfuncs.append(
            CFunction(name, symbol, f"{symbol}_casadi", f"{macro}_{name.upper()}", entry.get("description", ""), tuple(ins), tuple(outs),
                      int(g.n_instructions()), g)
        )
    return ExportPlan(
        model=model.name,
        prefix=prefix,
        macro=macro,
        spec_sha256=mf["spec_sha256"],
        tools=dict(mf.get("tools", {})),
        planar=bool(mf["planar"]),
        closed=bool(mf.get("closed", False)),
        joints=tuple(mf["joints"]),
        joint_types=tuple(mf["joint_types"]),
        independent=tuple(mf.get("independent", mf["joints"])),
        task_dim=int(mf["task_dim"]),
        example_posture=_example_posture(model),
        functions=tuple(cfuncs),
        complete=set(chosen) == set(available),
    )


# ----------------------------------------------------------------------------- casadi's C


@dataclass(frozen=True)
class WorkSizes:
    sz_arg: int
    sz_res: int
    sz_iw: int
    sz_w: int


_DEF = re.compile(r"^(?P<head>(?:CASADI_SYMBOL_EXPORT |static )*[A-Za-z_][\w \*]*?\b(?P<name>\w+))\((?P<params>[^()]*)\)\s*\{\s*$")
_WORK = re.compile(
    r"int (\w+)_work\(casadi_int \*sz_arg, casadi_int\* sz_res, casadi_int \*sz_iw, casadi_int \*sz_w\) \{\n"
    r"  if \(sz_arg\) \*sz_arg = (\d+);\n  if \(sz_res\) \*sz_res = (\d+);\n  if \(sz_iw\) \*sz_iw = (\d+);\n  if \(sz_w\) \*sz_w = (\d+);"
)
_EXPORTED = re.compile(r"^CASADI_SYMBOL_EXPORT (?P<decl>[^{]*?\))\s*\{")
_FORWARD = re.compile(
    r"^CASADI_SYMBOL_EXPORT int (?P<symbol>\w+)\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, casadi_real\* w, int mem\)\{\n"
    r"  return (?P<internal>casadi_f\d+)\(arg, res, iw, w, mem\);\n\}\n",
    re.M,
)
_GUARDED_READ = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_GLOBAL_HELPER = re.compile(r"^(?!static |CASADI_SYMBOL_EXPORT |#|/|\s|extern|\})(casadi_\w+ |void |int )(casadi_\w+\()")


def _silence_unused_parameters(lines: list[str]) -> list[str]:
    """casadi's uniform signatures leave parameters unused; ``(void)p;`` keeps ``-Wextra -Werror`` quiet.

    A parameter is marked only when its function body does not mention it, so the transform
    never changes what the code computes.
    """
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        m = _DEF.match(line)
        if not m:
            out.append(line)
            i += 1
            continue
        j = i + 1
        while j < len(lines) and lines[j] != "}":
            j += 1
        body = "\n".join(lines[i + 1 : j])
        unused = []
        for p in m.group("params").split(","):
            words = re.findall(r"\w+", p)
            if not words or words == ["void"]:
                continue
            if not re.search(rf"\b{re.escape(words[-1])}\b", body):
                unused.append(words[-1])
        out.append(line)
        if unused:
            out.append("  " + " ".join(f"(void){p};" for p in unused))
        out.extend(lines[i + 1 : j])
        i = j
    return out


def _read_inputs_unconditionally(plan: ExportPlan, text: str, sizes: dict[str, WorkSizes]) -> str:
    """Move casadi's "a NULL input reads as zeros" from every read to one check per input at the entry point.

    casadi guards each input element it reads (``a=arg[0]? arg[0][2] : 0;``). The branches split
    the straight-line body into blocks, which keeps gcc from pairing every ``sin``/``cos`` of one
    angle into one ``sincos`` call (measured on the UR5-like impulse: 5 of 6 pairs, 265 ns; all 6
    and 240 ns without the guards). The body now reads its inputs directly and the exported entry
    point replaces a NULL input by a pointer to zeros: the same semantics, the same arithmetic,
    bit-identical results. Only for SX functions, whose bodies call nothing else.
    """
    zeros = f"{plan.prefix}_casadi_zeros"
    biggest, rewritten = 1, 0
    for m in list(_FORWARD.finditer(text)):
        cf = next((c for c in plan.functions if c.casadi_symbol == m.group("symbol")), None)
        if cf is None or not cf.function.is_a("SXFunction"):
            continue
        internal, sz = m.group("internal"), sizes[cf.casadi_symbol]
        start = text.index(f"static int {internal}(const casadi_real** arg")
        end = text.index("\n}\n", start)
        body = _GUARDED_READ.sub(r"arg[\1][\2]", text[start:end])
        if re.search(r"\bcasadi_f\d+\(", body.split("{", 1)[1]) or re.search(r"arg\[\d+\]\s*\?", body):
            continue  # calls another function, or guards its inputs some other way: leave casadi's code as it is
        text = text[:start] + body + text[end:]
        rewritten += 1
        n_in = len(cf.inputs)
        biggest = max([biggest] + [a.size for a in cf.inputs])
        forward = (
            f"CASADI_SYMBOL_EXPORT int {cf.casadi_symbol}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem){{\n"
            f"  const casadi_real* a[{max(1, sz.sz_arg)}];\n"
            "  int i;\n"
            f"  for (i = 0; i < {n_in}; ++i) a[i] = arg[i] ? arg[i] : {zeros};  /* casadi: a NULL input reads as zeros */\n"
            + (f"  for (i = {n_in}; i < {sz.sz_arg}; ++i) a[i] = arg[i];\n" if sz.sz_arg > n_in else "")
            + f"  return {internal}(a, res, iw, w, mem);\n"
            "}\n"
        )
        text = text.replace(m.group(0), forward, 1)
    if not rewritten:
        return text
    first = text.index("static int casadi_f")
    decl = f"static const casadi_real {zeros}[{biggest}] = {{0}};  /* read in place of a NULL input */\n\n"
    return text[:first] + decl + text[first:]


def casadi_source(plan: ExportPlan) -> tuple[str, dict[str, WorkSizes], list[str]]:
    """casadi's C for every planned function, made warning-free; the work sizes it reports; its exported prototypes."""
    cg = ca.CodeGenerator(f"{plan.prefix}_casadi", {"with_header": False, "verbose": False})
    for cf in plan.functions:
        cg.add(cf.function)
    text = cg.dump()
    sizes: dict[str, WorkSizes] = {}
    for m in _WORK.finditer(text):
        sizes[m.group(1)] = WorkSizes(*(int(m.group(k)) for k in range(2, 6)))
    missing = [cf.casadi_symbol for cf in plan.functions if cf.casadi_symbol not in sizes]
    if missing:
        raise ExportError(f"casadi {ca.__version__}: could not read the work sizes of {', '.join(missing)} from the generated C")
    for cf in plan.functions:
        if sizes[cf.casadi_symbol].sz_iw:
            raise ExportError(f"{cf.name}: the generated C needs an integer work array, which the typed API does not provide")
    text = _read_inputs_unconditionally(plan, text, sizes)
    lines = text.splitlines()
    # casadi's helpers (casadi_sq, ...) are global but internal: file scope keeps the library's symbols prefixed
    lines = [_GLOBAL_HELPER.sub(r"static \1\2", ln) for ln in lines]
    lines = _silence_unused_parameters(lines)
    protos = []
    for ln in lines:
        m = _EXPORTED.match(ln)
        if m:
            decl = re.sub(r"\bcasadi_real\b", "double", m.group("decl"))
            protos.append(re.sub(r"\bcasadi_int\b", "long long int", decl) + ";")
    return "\n".join(lines).rstrip() + "\n", sizes, protos


# ----------------------------------------------------------------------------- rendering


def _banner(plan: ExportPlan, what: str, style: str = "c") -> list[str]:
    tools = ", ".join(f"{k} {v}" for k, v in sorted(plan.tools.items()))
    lines = [
        f"{plan.prefix}: {what}",
        "generated by impulsekit (export-c), do not edit. Regenerate with:",
        f"    impulsekit export-c {plan.model} --out DIR --prefix {plan.prefix}" + _functions_flag(plan),
        f"model {plan.model}, spec sha256 {plan.spec_sha256}",
        f"artifacts made with {tools}",
    ]
    if style == "c":
        return ["/* " + lines[0]] + [" * " + ln if ln else " *" for ln in lines[1:]] + [" */"]
    return ["# " + ln for ln in lines]


def _functions_flag(plan: ExportPlan) -> str:
    return "" if plan.complete else f" --functions {' '.join(plan.function_names)}"


def _posture_label(plan: ExportPlan, arg: CArg) -> str:
    if arg.cols == 1 and arg.rows == len(plan.joints) and arg.name in ("q", "joints"):
        return "joint positions, in order: " + ", ".join(plan.joints)
    if arg.cols == 1 and arg.rows == len(plan.independent) and arg.name in ("q", "qd", "qdd", "tau"):
        what = {"q": "joint positions", "qd": "joint velocities", "qdd": "joint accelerations", "tau": "joint loads (torque or force)"}[arg.name]
        return f"{what} of the independent joints: " + ", ".join(plan.independent)
    return ""


ARG_NOTES = {
    "direction": "contact normal n / stroke direction (normalised inside, any length > 0)",
    "speed": "contact speed along n, |v_I| (eq. 19)",
    "restitution": "coefficient of restitution e in [0, 1]",
    "workpiece_inverse_mass": "1 / M_c, the chip's inverse effective mass (0 for a rigid wall, eq. 13)",
    "velocity": "contact point velocity before impact v_I, base frame",
    "object_velocity": "workpiece velocity v_c, base frame",
}


def _signature(cf: CFunction) -> str:
    params = []
    for a in cf.inputs:
        params.append(f"double {a.name}" if a.scalar else f"const double *{a.name}")
    params += [f"double *{a.name}" for a in cf.outputs]
    params.append("double *work")
    return f"int {cf.symbol}({', '.join(params)})"


def _wrap(text: str, width: int = 96, indent: str = " *   ") -> list[str]:
    words, lines, cur = text.split(), [], ""
    for w in words:
        if cur and len(cur) + 1 + len(w) > width:
            lines.append(indent + cur)
            cur = w
        else:
            cur = f"{cur} {w}" if cur else w
    if cur:
        lines.append(indent + cur)
    return lines


def _arg_table(plan: ExportPlan, args: tuple[CArg, ...], output: bool) -> list[str]:
    width = max(len(a.name) for a in args)
    uwidth = max(len(a.unit) for a in args)
    lines = []
    for a in args:
        shape = a.shape if not (output and a.scalar) else "[1]"
        note = _posture_label(plan, a) or ARG_NOTES.get(a.name, "")
        lines.append((f" *   {a.name.ljust(width)}  {shape:<8} {a.unit.ljust(uwidth)}" + (f"  {note}" if note else "")).rstrip())
    return lines


def render_header(plan: ExportPlan, sizes: dict[str, WorkSizes], protos: list[str]) -> str:
    P, p = plan.macro, plan.prefix
    guard = f"{P}_H_INCLUDED"
    work_max = max((sizes[cf.casadi_symbol].sz_w for cf in plan.functions), default=0)
    L = _banner(plan, "the C API of the impulsekit model " + plan.model)
    kind = "closed-chain" if plan.closed else "serial"
    L += [
        "",
        "/*",
        f" * The model: {'planar' if plan.planar else 'spatial'} {kind}, {len(plan.joints)} joints (all joints, in order):",
    ]
    L += [f" *   {i:2d}  {j} ({t})" for i, (j, t) in enumerate(zip(plan.joints, plan.joint_types))]
    L += [f" * independent joints ({len(plan.independent)}): {', '.join(plan.independent)}"]
    if plan.closed:
        L += [
            " * A closed chain: functions take every joint ('joints', an assembled posture satisfying the",
            f" * closure, see {p}_closure if exported); dynamics quantities refer to the independent joints.",
        ]
    L += [
        f" * Task space: the contact point, {plan.task_dim} components ({'x, y' if plan.task_dim == 2 else 'x, y, z'}) in the base frame.",
        " *",
        " * Conventions",
        " * - SI units: rad, m, s, kg, N. Each argument's unit is listed with its function; 'a | b | c' gives",
        " *   the unit by joint type, revolute first (the inertia's kg m^2 | kg m | kg: entries between two",
        " *   revolute joints, a revolute and a prismatic one, two prismatic ones).",
        " * - Every array is dense and column-major, as in CasADi: element (i, j) of an r x c argument is",
        " *   at index i + j*r. Vector inputs are pointers to at least the listed number of doubles; scalar",
        " *   inputs are passed by value; every output is a pointer (a scalar output: to one double).",
        " * - An output pointer may be NULL: that output is then not written. A NULL vector input reads as",
        " *   zeros (CasADi's convention).",
        f" * - work: caller-owned scratch of {P}_<FUNCTION>_WORK doubles ({P}_WORK_MAX covers every function);",
        " *   NULL is fine when that size is 0, as it is for every function generated from CasADi SX graphs.",
        " * - Nothing is allocated, no state is kept and no global data is written: every function is",
        " *   re-entrant and thread-safe (give each thread its own work array). Only libm is needed.",
        " * - Return value: 0 on success (non-zero is reserved for errors; these functions do not fail).",
        " * - No input is checked. Non-finite inputs give non-finite outputs. At a kinematic singularity",
        " *   the mobility n^T G I*^-1 G^T n is 0 and the rigid-wall impulse (workpiece_inverse_mass = 0)",
        " *   divides by it: check the mobility before trusting the impulse.",
        " */",
        "",
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        "#ifdef __cplusplus",
        'extern "C" {',
        "#endif",
        "",
        f'#define {P}_SPEC_SHA256 "{plan.spec_sha256}"',
        f"#define {P}_N_JOINTS {len(plan.joints)}",
        f"#define {P}_N_INDEPENDENT {len(plan.independent)}",
        f"#define {P}_TASK_DIM {plan.task_dim}",
        f"#define {P}_WORK_MAX {work_max}",
        "",
        f"/* name of joint i (0 <= i < {P}_N_JOINTS), \"chain/joint\"; NULL out of range */",
        f"const char *{p}_joint_name(int i);",
        "/* sha256 of the spec the model was derived from (the same as the macro) */",
        f"const char *{p}_spec_sha256(void);",
    ]
    for cf in plan.functions:
        sz = sizes[cf.casadi_symbol]
        L += ["", f"/* {'-' * 86}", f" * {cf.symbol}: {cf.name}"]
        L += _wrap(cf.description or cf.name, indent=" * ")
        L += [" *", " * inputs"] + _arg_table(plan, cf.inputs, False)
        L += [" * outputs"] + _arg_table(plan, cf.outputs, True)
        L += [f" * work: {cf.macro}_WORK doubles ({sz.sz_w}); {cf.instructions} casadi instructions", " */"]
        L += [f"#define {cf.macro}_WORK {sz.sz_w}", f"{_signature(cf)};", f"int {cf.symbol}_work_size(void);"]
    L += [
        "",
        f"/* {'-' * 86}",
        " * The CasADi calling convention: the same functions as casadi's generated code exposes them,",
        " * for casadi.external() and tools built on it. arg[i] / res[i] point to the i-th input / output",
        " * (dense, column-major); iw, w: work sized by the *_casadi_work function; mem: 0.",
        " */",
    ]
    L += protos
    L += ["", "#ifdef __cplusplus", '} /* extern "C" */', "#endif", "", f"#endif /* {guard} */", ""]
    return "\n".join(L)


def render_source(plan: ExportPlan, casadi_c: str, sizes: dict[str, WorkSizes]) -> str:
    p = plan.prefix
    L = _banner(plan, "casadi-generated functions of the model and their typed wrappers (C99, libm only)")
    L += [
        "",
        f'#include "{p}.h"  /* first: the compiler checks every definition below against the header */',
        "",
        "/* ======================================================================== casadi's code",
        f" * Generated by CasADi {ca.__version__}'s CodeGenerator from the model's functions: content generated by the CasADi",
        " * runtime is not copyrighted; template code copied from CasADi's source is permissively licensed (MIT-0).",
        " * impulsekit only renames the functions, makes casadi's internal helpers static, marks unused",
        " * parameters with (void), and checks each input for NULL once at the entry point instead of at",
        " * every read (the same results; see runtime/cexport.py). */",
        casadi_c.rstrip(),
        "",
        "/* ======================================================================== typed wrappers */",
        "",
        "/* a switch, not a table of pointers: the library has no relocated data at all */",
        f"const char *{p}_joint_name(int i) {{",
        "  switch (i) {",
    ]
    L += [f'    case {i}: return "{j}";' for i, j in enumerate(plan.joints)]
    L += [
        "    default: return 0;",
        "  }",
        "}",
        "",
        f"const char *{p}_spec_sha256(void) {{",
        f"  return {plan.macro}_SPEC_SHA256;",
        "}",
    ]
    for cf in plan.functions:
        sz = sizes[cf.casadi_symbol]
        L += ["", _signature(cf) + " {", f"  const double *arg[{max(1, sz.sz_arg)}];", f"  double *res[{max(1, sz.sz_res)}];"]
        for k, a in enumerate(cf.inputs):
            L.append(f"  arg[{k}] = {'&' if a.scalar else ''}{a.name};")
        for k, a in enumerate(cf.outputs):
            L.append(f"  res[{k}] = {a.name};")
        L += [f"  return {cf.casadi_symbol}(arg, res, 0, work, 0);", "}", ""]
        L += [f"int {cf.symbol}_work_size(void) {{", f"  return {cf.macro}_WORK;", "}"]
    return "\n".join(L) + "\n"


def example_inputs(plan: ExportPlan, cf: CFunction) -> list[tuple[CArg, list[float]]]:
    """The example's input values: the posture, +x, the paper's speed, e = 0, the soft material."""
    out = []
    for a in cf.inputs:
        unit_x = [1.0] + [0.0] * (a.size - 1)
        if a.name in ("q", "joints") and a.size == len(plan.example_posture):
            v = list(plan.example_posture)
        elif a.name == "direction":
            v = unit_x
        elif a.name == "speed":
            v = [EXAMPLE_SPEED]
        elif a.name == "velocity":
            v = [EXAMPLE_SPEED * x for x in unit_x]
        elif a.name == "workpiece_inverse_mass":
            v = [1.0 / EXAMPLE_WORKPIECE_MASS]
        elif a.name == "qd":
            v = [0.5] * a.size
        else:  # restitution, object_velocity, qdd, tau, anything new: zero
            v = [0.0] * a.size
        out.append((a, v))
    return out


def _c_double(x: float) -> str:
    r = repr(float(x))
    return r if ("." in r or "e" in r or "n" in r) else r + ".0"


def render_example(plan: ExportPlan) -> str:
    p, P = plan.prefix, plan.macro
    posture_input = next((a for cf in plan.functions for a in cf.inputs if a.name in ("q", "joints")), None)
    n_post = posture_input.size if posture_input else 0
    L = _banner(plan, "example: every exported function at one posture (the impulse first)")
    L += [
        "",
        "/* Usage: ./example [q_1 ... q_n]   (n joint positions; default: the posture below)",
        " * Prints one line per output, 'function.output = v1 v2 ...' (column-major), with 17 digits. */",
        "",
        "#include <stdio.h>",
        "#include <stdlib.h>",
        "",
        f'#include "{p}.h"',
        "",
        "static void print_array(const char *function, const char *output, const double *v, int n, const char *unit) {",
        "  int i;",
        '  printf("%s.%s =", function, output);',
        '  for (i = 0; i < n; ++i) printf(" %.17g", v[i]);',
        '  printf("  [%s]\\n", unit);',
        "}",
        "",
        "int main(int argc, char **argv) {",
        f"  static double work[{P}_WORK_MAX + 1];  /* one scratch array serves every function */",
        f"  double posture[{max(1, n_post)}] = {{{', '.join(_c_double(x) for x in plan.example_posture[:n_post]) or '0.0'}}};",
        "  int i;",
        f"  if (argc != 1 && argc != {n_post + 1}) {{",
        f'    fprintf(stderr, "usage: %s [q_1 ... q_{n_post}]\\n", argv[0]);',
        "    return 2;",
        "  }",
        f"  for (i = 1; i < argc && i <= {n_post}; ++i) {{",
        "    char *end;",
        "    posture[i - 1] = strtod(argv[i], &end);",
        "    if (*end != '\\0' || end == argv[i]) {",
        '      fprintf(stderr, "%s: not a number: %s\\n", argv[0], argv[i]);',
        "      return 2;",
        "    }",
        "  }",
        f'  printf("{plan.model} (prefix {p}, spec %.12s...) at posture [", {p}_spec_sha256());',
    ]
    L += [
        f"  for (i = 0; i < {n_post}; ++i) printf(\"%s%g\", i ? \", \" : \"\", posture[i]);",
        '  printf("] rad or m\\n");',
    ]
    for cf in plan.functions:
        L += ["  {"]
        for a, v in example_inputs(plan, cf):
            if a.name in ("q", "joints") and a.size == n_post:
                continue
            if a.scalar:
                L.append(f"    const double {a.name} = {_c_double(v[0])};")
            else:
                L.append(f"    const double {a.name}[{a.size}] = {{{', '.join(_c_double(x) for x in v)}}};")
        for a in cf.outputs:
            L.append(f"    double {a.name}[{a.size}];")
        call_args = []
        for a in cf.inputs:
            call_args.append("posture" if a.name in ("q", "joints") and a.size == n_post else a.name)
        call_args += [a.name for a in cf.outputs] + ["work"]
        L.append(f"    if ({cf.symbol}({', '.join(call_args)}) != 0) {{")
        L.append(f'      fprintf(stderr, "{cf.symbol} failed\\n");')
        L.append("      return 1;")
        L.append("    }")
        if cf.name == "impulse":
            L.append(
                '    printf("impulse F_imp = %.6g N s (direction +x, speed %g m/s, e = %g, workpiece %g kg); arm effective mass %.6g kg\\n", '
                "impulse[0], speed, restitution, 1.0 / workpiece_inverse_mass, 1.0 / mobility[0]);"
            )
        for a in cf.outputs:
            L.append(f'    print_array("{cf.name}", "{a.name}", {a.name}, {a.size}, "{a.unit}");')
        L.append("  }")
    L += ["  return 0;", "}", ""]
    return "\n".join(L)


def render_makefile(plan: ExportPlan) -> str:
    p = plan.prefix
    L = _banner(plan, "builds lib" + p + ".a, lib" + p + ".so and the example", style="make")
    L += [
        "#",
        "#   make                 # static and shared library, example program",
        '#   make CFLAGS="-O3"    # any flags; the code is C99 and clean under -std=c99 -pedantic -Wall -Wextra -Werror',
        "#   make run             # build and run the example",
        "",
        "CC ?= cc",
        "AR ?= ar",
        "CFLAGS ?= -O2 -std=c99 -pedantic -Wall -Wextra",
        "LDLIBS = -lm",
        "",
        f"NAME = {p}",
        "",
        ".PHONY: all run clean",
        "",
        "all: lib$(NAME).a lib$(NAME).so example",
        "",
        "$(NAME).o: $(NAME).c $(NAME).h",
        "\t$(CC) $(CPPFLAGS) $(CFLAGS) -c $(NAME).c -o $@",
        "",
        "$(NAME).pic.o: $(NAME).c $(NAME).h",
        "\t$(CC) $(CPPFLAGS) $(CFLAGS) -fPIC -c $(NAME).c -o $@",
        "",
        "lib$(NAME).a: $(NAME).o",
        "\t$(AR) rcs $@ $(NAME).o",
        "",
        "lib$(NAME).so: $(NAME).pic.o",
        "\t$(CC) $(CFLAGS) $(LDFLAGS) -shared -o $@ $(NAME).pic.o $(LDLIBS)",
        "",
        "example.o: example.c $(NAME).h",
        "\t$(CC) $(CPPFLAGS) $(CFLAGS) -c example.c -o $@",
        "",
        "example: example.o lib$(NAME).a",
        "\t$(CC) $(CFLAGS) $(LDFLAGS) -o $@ example.o lib$(NAME).a $(LDLIBS)",
        "",
        "run: example",
        "\t./example",
        "",
        "clean:",
        "\trm -f $(NAME).o $(NAME).pic.o lib$(NAME).a lib$(NAME).so example.o example",
        "",
    ]
    return "\n".join(L)


def render_readme(plan: ExportPlan, sizes: dict[str, WorkSizes]) -> str:
    p, P = plan.prefix, plan.macro
    L = [
        f"# `{p}`: C code of the impulsekit model `{plan.model}`",
        "",
        "Generated by `impulsekit export-c` (do not edit). Regenerate with",
        "",
        "```",
        f"impulsekit export-c {plan.model} --out DIR --prefix {p}" + _functions_flag(plan),
        "```",
        "",
        f"Model `{plan.model}`, spec sha256 `{plan.spec_sha256}`; {'planar' if plan.planar else 'spatial'}, "
        f"{'closed chain' if plan.closed else 'serial'}, {len(plan.joints)} joints ({', '.join(plan.joints)}), "
        f"independent: {', '.join(plan.independent)}.",
        "",
        "| file | what |",
        "|---|---|",
        f"| `{p}.h` | the API: one documented function per quantity, sizes, conventions |",
        f"| `{p}.c` | casadi's generated code for every function and the typed wrappers (C99, libm only) |",
        "| `example.c` | prints every function's outputs at one posture, the impulse first |",
        f"| `Makefile` | `lib{p}.a`, `lib{p}.so`, `example` |",
        "| `export.json` | what was exported: prefix, functions, file hashes |",
        "",
        "## Build and run",
        "",
        "```",
        "make            # CC, CFLAGS, LDFLAGS as usual; default CFLAGS: -O2 -std=c99 -pedantic -Wall -Wextra",
        "./example       # or ./example q1 ... qn",
        f"cc -O2 -c controller.c && cc controller.o lib{p}.a -lm   # in your controller",
        "```",
        "",
        "## Use",
        "",
        "```c",
        f'#include "{p}.h"',
        "",
    ]
    imp = next((cf for cf in plan.functions if cf.name == "impulse"), None)
    if imp is not None:
        n_q = imp.inputs[0].size
        posture = ", ".join(f"{x:.6g}" for x in plan.example_posture[:n_q])
        L += [
            f"double q[{n_q}] = {{{posture}}}, n[{plan.task_dim}] = {{1, 0{', 0' if plan.task_dim == 3 else ''}}};",
            "double impulse, mobility;",
            f"{p}_impulse(q, n, 0.6 /* m/s */, 0.0 /* e */, 1.0 / 0.35 /* 1/kg */, &impulse, &mobility, NULL);",
        ]
    else:
        L.append(f"/* see {p}.h for each function's arguments */")
    L += [
        "```",
        "",
        "- Every array is dense and column-major (CasADi's layout): element (i, j) of an r x c argument is at `i + j*r`.",
        "- Scalar inputs are passed by value, everything else by pointer; an output pointer may be NULL (not written), a NULL vector input reads as zeros.",
        f"- `work`: caller-owned scratch of `{P}_<FUNCTION>_WORK` doubles (`{P}_WORK_MAX` covers all; currently "
        f"{max((s.sz_w for s in sizes.values()), default=0)}, so NULL is fine).",
        "- No allocation, no state, no writable global data: every function is re-entrant and thread-safe.",
        f"- Every external symbol starts with `{p}_`: several models link into one program (export each with its own `--prefix`).",
        "- No input checks: at a kinematic singularity the mobility is 0 and the rigid-wall impulse is not finite.",
        "- `<name>_casadi` functions expose the same code in the CasADi calling convention (for `casadi.external`).",
        "",
        "## Functions",
        "",
        "| function | inputs | outputs | what |",
        "|---|---|---|---|",
    ]
    for cf in plan.functions:
        ins = ", ".join(f"`{a.name}` {a.shape}" for a in cf.inputs)
        outs = ", ".join(f"`{a.name}` {a.shape} {a.unit}" for a in cf.outputs)
        cells = [f"`{cf.symbol}`", ins, outs, cf.description]
        L.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    L.append("")
    return "\n".join(L)


def render(plan: ExportPlan) -> dict[str, str]:
    """Every file of the package as ``{name: text}``, deterministic for the same plan."""
    casadi_c, sizes, protos = casadi_source(plan)
    files = {
        f"{plan.prefix}.h": render_header(plan, sizes, protos),
        f"{plan.prefix}.c": render_source(plan, casadi_c, sizes),
        "example.c": render_example(plan),
        "Makefile": render_makefile(plan),
        "README.md": render_readme(plan, sizes),
    }
    info = {
        "format": EXPORT_FORMAT,
        "generated_by": f"{GENERATED_BY} (generated, do not edit)",
        "model": plan.model,
        "prefix": plan.prefix,
        "spec_sha256": plan.spec_sha256,
        "tools": plan.tools,
        "casadi_codegen": ca.__version__,
        "functions": {
            cf.name: {
                "symbol": cf.symbol,
                "casadi_symbol": cf.casadi_symbol,
                "work": sizes[cf.casadi_symbol].sz_w,
                "sz_arg": sizes[cf.casadi_symbol].sz_arg,
                "sz_res": sizes[cf.casadi_symbol].sz_res,
                "instructions": cf.instructions,
                "inputs": [{"name": a.name, "shape": [a.rows, a.cols], "unit": a.unit} for a in cf.inputs],
                "outputs": [{"name": a.name, "shape": [a.rows, a.cols], "unit": a.unit} for a in cf.outputs],
            }
            for cf in plan.functions
        },
        "files": {name: hashlib.sha256(text.encode()).hexdigest() for name, text in sorted(files.items())},
    }
    files[EXPORT_JSON] = json.dumps(info, indent=2, sort_keys=True) + "\n"
    return files


# ----------------------------------------------------------------------------- writing


def _is_export(path: Path) -> bool:
    try:
        info = json.loads((path / EXPORT_JSON).read_text())
    except (OSError, ValueError):
        return False
    return isinstance(info, dict) and str(info.get("generated_by", "")).startswith(GENERATED_BY)


def check_out_dir(out_dir: str | os.PathLike) -> Path:
    """``out_dir`` may be new, empty, or a previous export (replaced whole); anything else is refused."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ExportError(f"--out {out}: expected a directory, got a file")
    if out.is_dir() and any(out.iterdir()) and not _is_export(out):
        raise ExportError(f"--out {out}: expected a new, empty or previously exported directory, got one with other files (not overwritten)")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ExportError(f"--out {out}: expected a directory path, got a file {parent} on the way")
            break
    return out


def write_package(files: dict[str, str], out_dir: str | os.PathLike) -> Path:
    """Write ``files`` into ``out_dir`` atomically: a temporary sibling, then one rename."""
    out = check_out_dir(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        for name, text in sorted(files.items()):
            (tmp / name).write_text(text)
        os.chmod(tmp, 0o755)
        if out.exists():
            old = out.with_name(f".{out.name}.old.{os.getpid()}")
            out.rename(old)
            tmp.rename(out)
            shutil.rmtree(old)
        else:
            tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def export_c(model, out_dir: str | os.PathLike, prefix: str | None = None, functions=None) -> Path:
    """Export ``model`` (a loaded model, a bundled name or a ``generated/<model>/`` path) as a C package.

    Returns the package directory. See the module docstring for what it contains.
    """
    if not hasattr(model, "manifest"):
        from impulsekit.model import load

        model = load(model)
    check_out_dir(out_dir)  # fail before generating anything
    plan = plan_export(model, prefix=prefix, functions=functions)
    files = render(plan)
    path = write_package(files, out_dir)
    log.info("exported %d functions of %s to %s (prefix %s)", len(plan.functions), plan.model, path, plan.prefix)
    return path
