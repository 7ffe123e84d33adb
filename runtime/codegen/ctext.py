"""casadi's C for a plan: what ``casadi.CodeGenerator`` options give, and the few rewrites they cannot.

The code generator is asked for everything it offers (:data:`CODEGEN_OPTIONS`: symbol prefix, no
header, ``casadi_real``/``casadi_int`` types, no memory struct, C not C++, no main or mex). What
remains is rewritten here and nowhere else, each rewrite on a pattern of casadi's text:

- the work sizes are read from casadi's ``<name>_work`` functions (:data:`WORK`; the generated
  code's work differs from the virtual machine's ``Function.sz_w()``);
- each input is checked for NULL once at the entry point instead of at every read
  (:data:`FORWARD`, :data:`GUARDED_READ`; see :func:`read_inputs_unconditionally`);
- casadi's internal helpers (``casadi_sq``, ...) get file scope (:data:`HELPER_DEFINE`, :data:`GLOBAL_HELPER`);
- unused parameters are marked ``(void)p;`` for ``-Wextra -Werror`` (:data:`DEFINITION`);
- the exported prototypes are collected for the header (:data:`EXPORTED`);
- in single precision (``--precision float``), every floating literal gets an ``f`` suffix (the
  value rounded to float) and every libm call its float form (``sin`` -> ``sinf``; :data:`LITERAL`,
  :data:`LIBM_CALL`, :func:`single_precision`), so no double is computed, promoted or emulated;
- the package is split into translation units (:func:`casadi_units`): casadi's configuration
  functions once (:func:`config_code`), each function alone without them (:func:`function_code`,
  :data:`CONFIG_HEAD`).

Every rewrite first checks that the pattern it expects is there and raises
:class:`impulsekit.core.errors.ExportError` naming the pattern when it is not (a casadi upgrade
that changed its text), instead of silently emitting different C.
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass, replace

import casadi as ca

from impulsekit.codegen.plan import CFunction, ExportPlan
from impulsekit.core.errors import ExportError

CASADI_REAL = "double"
CASADI_INT = "long long int"

LIBM_FLOAT = (
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh", "exp", "expm1",
    "log", "log1p", "log10", "pow", "sqrt", "cbrt", "hypot", "fabs", "floor", "ceil", "fmod", "fmin", "fmax", "erf", "erfc",
    "round", "trunc", "copysign",
)  # fmt: skip
"""The C99 libm functions whose float forms (``sinf``, ...) a single-precision package calls."""
LIBM_CALL = re.compile(r"(?<![\w.])(" + "|".join(LIBM_FLOAT) + r")\(")
LITERAL = re.compile(r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![\w.])")
"""A floating literal of casadi's text (``1.``, ``4.2499999999999999e-01``, ``1e-10``); integers are left alone."""


def codegen_options(plan: ExportPlan) -> dict:
    """casadi's ``CodeGenerator`` options for a plan (casadi 3.8's defaults, spelled out, with our prefix).

    Parameters
    ----------
    plan : ExportPlan
        The export plan.

    Returns
    -------
    dict
        The options, by ``casadi.CodeGenerator`` keyword.
    """
    extra = {"avoid_stack": True} if plan.caller_work else {}  # intermediates in w[], sized by <name>_work
    return {
        **extra,
        "prefix": f"{plan.prefix}_casadi",  # internal symbols: <prefix>_casadi_f0, ... (casadi appends "_")
        "with_header": False,  # the package's header is ours (typed API, documentation)
        "casadi_real": plan.real,
        "casadi_int": CASADI_INT,
        "with_mem": False,  # no memory struct: the functions keep no state
        "with_export": True,
        "cpp": False,
        "main": False,
        "mex": False,
        "include_math": True,
        "verbose": False,
    }


@dataclass(frozen=True)
class WorkSizes:
    """The work sizes of one function as casadi's ``<symbol>_work`` reports them.

    Parameters
    ----------
    sz_arg, sz_res : int
        Lengths of the argument and result pointer arrays.
    sz_iw : int
        Length of the integer work array.
    sz_w : int
        Length of the real work array.
    """
    sz_arg: int
    sz_res: int
    sz_iw: int
    sz_w: int


DEFINITION = re.compile(r"^(?P<head>(?:CASADI_SYMBOL_EXPORT |static )*[A-Za-z_][\w \*]*?\b(?P<name>\w+))\((?P<params>[^()]*)\)\s*\{\s*$")
WORK = re.compile(
    r"int (\w+)_work\(casadi_int \*sz_arg, casadi_int\* sz_res, casadi_int \*sz_iw, casadi_int \*sz_w\) \{\n"
    r"  if \(sz_arg\) \*sz_arg = (\d+);\n  if \(sz_res\) \*sz_res = (\d+);\n  if \(sz_iw\) \*sz_iw = (\d+);\n  if \(sz_w\) \*sz_w = (\d+);"
)
EXPORTED = re.compile(r"^CASADI_SYMBOL_EXPORT (?P<decl>[^{]*?\))\s*\{")
FORWARD = re.compile(
    r"^CASADI_SYMBOL_EXPORT int (?P<symbol>\w+)\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, casadi_real\* w, int mem\)\{\n"
    r"  return (?P<internal>casadi_f\d+)\(arg, res, iw, w, mem\);\n\}\n",
    re.M,
)
GUARDED_READ = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
GLOBAL_HELPER = re.compile(r"^(?!static |CASADI_SYMBOL_EXPORT |#|/|\s|extern|\})(casadi_\w+ |void |int )(casadi_\w+\()")
HELPER_DEFINE = re.compile(r"^#define (casadi_(?!f\d+\b|s\d+\b)\w+) CASADI_PREFIX\(\w+\)$", re.M)
CONFIG_HEAD = "/* Configuration this file was compiled with */"
"""Where casadi's configuration functions (``<prefix>_casadi_casadi_version``, ...) start."""
INTERNAL_DEFINITION = "static int {internal}(const casadi_real** arg"
"""Where casadi defines the body a FORWARD entry point calls."""


def expect(found, pattern: str, what: str, where: str):
    """``found`` or raise: casadi's text lacks ``pattern`` that the rewrite ``what`` relies on.

    Parameters
    ----------
    found : object
        The match (or any value); falsy when the pattern was not found.
    pattern : str
        The pattern, as named in the message.
    what : str
        The rewrite that relies on it.
    where : str
        The C symbol or text it was looked for in.

    Returns
    -------
    object
        ``found``.

    Raises
    ------
    ExportError
        ``found`` is falsy (casadi's code generator changed its text).
    """
    if not found:
        raise ExportError(
            f"casadi {ca.__version__}: the generated C of {where} has no match for the pattern {pattern} "
            f"that impulsekit's rewrite '{what}' expects (casadi's code generator changed its text; update impulsekit/codegen/ctext.py)"
        )
    return found


def _pattern(regex) -> str:
    return regex.pattern if hasattr(regex, "pattern") else str(regex)


def work_sizes(plan: ExportPlan, text: str) -> dict[str, WorkSizes]:
    """The work sizes casadi's ``<symbol>_work`` functions report, for every planned function.

    Parameters
    ----------
    plan : ExportPlan
        The export plan.
    text : str
        casadi's generated C.

    Returns
    -------
    dict of str to WorkSizes
        By casadi symbol.

    Raises
    ------
    ExportError
        A function's ``_work`` is missing, or it needs an integer work array.
    """
    sizes = {m.group(1): WorkSizes(*(int(m.group(k)) for k in range(2, 6))) for m in WORK.finditer(text)}
    for cf in plan.functions:
        expect(cf.casadi_symbol in sizes, f"WORK ({WORK.pattern!r})", "read the work sizes", cf.casadi_symbol)
        if sizes[cf.casadi_symbol].sz_iw:
            raise ExportError(f"{cf.name}: the generated C needs an integer work array, which the typed API does not provide")
    return sizes


def silence_unused_parameters(lines: list[str]) -> list[str]:
    """casadi's uniform signatures leave parameters unused; ``(void)p;`` keeps ``-Wextra -Werror`` quiet.

    A parameter is marked only when its function body does not mention it, so the transform
    never changes what the code computes.

    Parameters
    ----------
    lines : list of str
        The C source's lines.

    Returns
    -------
    list of str
        The lines with a ``(void)p;`` line after each definition that leaves parameters unused.

    Raises
    ------
    ExportError
        A casadi function definition does not match :data:`DEFINITION`.
    """
    for ln in lines:
        if ln.startswith("static int casadi_f"):
            expect(DEFINITION.match(ln), f"DEFINITION ({DEFINITION.pattern!r})", "mark unused parameters", ln[:40])
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        m = DEFINITION.match(line)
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


def read_inputs_unconditionally(plan: ExportPlan, text: str, sizes: dict[str, WorkSizes]) -> str:
    """Move casadi's "a NULL input reads as zeros" from every read to one check per input at the entry point.

    casadi guards each input element it reads (``a=arg[0]? arg[0][2] : 0;``). The branches split
    the straight-line body into blocks, which keeps gcc from pairing every ``sin``/``cos`` of one
    angle into one ``sincos`` call (``bench/reports/c.md`` measures the difference). The body now reads its inputs directly and the exported entry
    point replaces a NULL input by a pointer to zeros: the same semantics, the same arithmetic,
    bit-identical results. Only for SX functions, whose bodies call nothing else.

    Parameters
    ----------
    plan : ExportPlan
        The export plan.
    text : str
        casadi's generated C.
    sizes : dict of str to WorkSizes
        The work sizes by casadi symbol (:func:`work_sizes`).

    Returns
    -------
    str
        The rewritten C.

    Raises
    ------
    ExportError
        An entry point, internal definition or guarded read is not where the rewrite expects it.
    """
    zeros = f"{plan.prefix}_casadi_zeros"
    biggest, rewritten = 1, 0
    forwards = {m.group("symbol"): m for m in FORWARD.finditer(text)}
    for cf in plan.functions:
        m = expect(forwards.get(cf.casadi_symbol), f"FORWARD ({FORWARD.pattern!r})", "check inputs for NULL once", cf.casadi_symbol)
        if not cf.function.is_a("SXFunction"):
            continue
        internal, sz = m.group("internal"), sizes[cf.casadi_symbol]
        head = INTERNAL_DEFINITION.format(internal=internal)
        start = text.find(head)
        expect(start >= 0, f"INTERNAL_DEFINITION ({head!r})", "check inputs for NULL once", cf.casadi_symbol)
        end = text.index("\n}\n", start)
        body = GUARDED_READ.sub(r"arg[\1][\2]", text[start:end])
        if re.search(r"\bcasadi_f\d+\(", body.split("{", 1)[1]):
            continue  # calls another function: leave casadi's code as it is
        unguarded = not re.search(r"arg\[\d+\]\s*\?", body)
        expect(unguarded, f"GUARDED_READ ({GUARDED_READ.pattern!r})", "check inputs for NULL once", cf.casadi_symbol)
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



def float_literal(text: str) -> str:
    """A C floating literal as the nearest float, spelled so that it reads back exactly (``0.425f``).

    Parameters
    ----------
    text : str
        The literal as casadi wrote it (a double).

    Returns
    -------
    str
        The float literal, with an ``f`` suffix.
    """
    x = struct.unpack("f", struct.pack("f", float(text)))[0]
    for digits in range(6, 10):  # the shortest decimal that reads back as the same float (9 always does)
        r = f"{x:.{digits}g}"
        if struct.unpack("f", struct.pack("f", float(r)))[0] == x:
            break
    if "." not in r and "e" not in r:
        r += "."
    return r + "f"


def single_precision(plan: ExportPlan, lines: list[str]) -> list[str]:
    """A float package computes in float only: ``f``-suffixed literals and libm's float functions.

    Applied to code lines only (not comments or preprocessor lines), and only when ``plan`` is
    single precision. casadi's ``casadi_real`` is already ``float`` there (its option); without this
    rewrite each ``1.5`` and ``sin(x)`` would promote the expression to double, which an FPU with
    single precision only (Cortex-M4F) emulates in software.

    Parameters
    ----------
    plan : ExportPlan
        The export plan.
    lines : list of str
        The C source's lines.

    Returns
    -------
    list of str
        The lines, rewritten when ``plan.precision`` is float.

    Raises
    ------
    ExportError
        A float package still has ``double`` in its code (casadi's text changed).
    """
    if plan.real != "float":
        return lines
    out = []
    for ln in lines:
        code = ln.lstrip()
        if not code or code.startswith(("/*", "*", "#", "//")):
            out.append(ln)
            continue
        ln = LITERAL.sub(lambda m: float_literal(m.group(1)), ln)
        out.append(LIBM_CALL.sub(lambda m: m.group(1) + "f(", ln))
    left = [ln for ln in out if re.search(r"\bdouble\b", ln) and not ln.lstrip().startswith(("/*", "*"))]
    expect(not left, "no 'double' in a float package's code", "compute in single precision", left[0][:60] if left else "")
    return out


def static_helpers(lines: list[str]) -> list[str]:
    """casadi's helpers (``casadi_sq``, ...) are global but internal: file scope keeps the library's symbols prefixed.

    Parameters
    ----------
    lines : list of str
        The C source's lines.

    Returns
    -------
    list of str
        The lines with each global helper definition made ``static``.

    Raises
    ------
    ExportError
        A helper's definition matches neither ``static`` nor :data:`GLOBAL_HELPER`.
    """
    text = "\n".join(lines)
    for name in HELPER_DEFINE.findall(text):
        defs = [ln for ln in lines if re.match(rf"^(static )?[\w \*]*\b{name}\(", ln) and not ln.startswith("#")]
        ok = any(ln.startswith("static ") or GLOBAL_HELPER.match(ln) for ln in defs) or not defs
        expect(ok, f"GLOBAL_HELPER ({GLOBAL_HELPER.pattern!r})", "give casadi's helpers file scope", name)
    return [GLOBAL_HELPER.sub(r"static \1\2", ln) for ln in lines]


def prototypes(plan: ExportPlan, lines: list[str]) -> list[str]:
    """Declarations of every function casadi exports, in the header's types (``casadi_real`` -> double, ...).

    Parameters
    ----------
    plan : ExportPlan
        The export plan.
    lines : list of str
        The C source's lines.

    Returns
    -------
    list of str
        One declaration per exported function, ending in ``;``.

    Raises
    ------
    ExportError
        A planned function has no exported definition.
    """
    protos = []
    for ln in lines:
        m = EXPORTED.match(ln)
        if m:
            decl = re.sub(r"\bcasadi_real\b", plan.real, m.group("decl"))
            protos.append(re.sub(r"\bcasadi_int\b", CASADI_INT, decl) + ";")
    for cf in plan.functions:
        found = any(f" {cf.casadi_symbol}(" in p for p in protos)
        expect(found, f"EXPORTED ({EXPORTED.pattern!r})", "declare casadi's functions in the header", cf.casadi_symbol)
    return protos


def _generator(plan: ExportPlan) -> ca.CodeGenerator:
    return ca.CodeGenerator(f"{plan.prefix}_casadi", codegen_options(plan))


def casadi_code(plan: ExportPlan) -> str:
    """casadi's C for every planned function in one text, as its code generator writes it.

    Parameters
    ----------
    plan : ExportPlan
        The export plan.

    Returns
    -------
    str
        The generated C source.
    """
    cg = _generator(plan)
    for cf in plan.functions:
        cg.add(cf.function)
    return cg.dump()


def config_code(plan: ExportPlan) -> str:
    """casadi's C with no function: the prelude and the ``<prefix>_casadi_casadi_version``/``_int_size``/``_real_size`` functions.

    The package's common unit holds it; every function's unit drops its copy (:func:`function_code`).

    Parameters
    ----------
    plan : ExportPlan
        The export plan.

    Returns
    -------
    str
        The generated C source, holding :data:`CONFIG_HEAD`.

    Raises
    ------
    ExportError
        casadi's text has no :data:`CONFIG_HEAD`.
    """
    text = _generator(plan).dump()
    expect(CONFIG_HEAD in text, f"CONFIG_HEAD ({CONFIG_HEAD!r})", "emit casadi's configuration functions once", "an empty code generator")
    return text


def _config_block(config: str) -> str:
    return config[config.index(CONFIG_HEAD) :].rstrip() + "\n"


def function_code(plan: ExportPlan, cf: CFunction, config: str) -> str:
    """casadi's C for one function alone (its own translation unit), without the configuration functions.

    Parameters
    ----------
    plan : ExportPlan
        The export plan.
    cf : CFunction
        The function (one of ``plan.functions``).
    config : str
        :func:`config_code`'s text, whose configuration block is cut from this unit (the common
        unit defines those external symbols once).

    Returns
    -------
    str
        The generated C source of ``cf``.

    Raises
    ------
    ExportError
        casadi's text of ``cf`` does not hold the configuration block.
    """
    cg = _generator(plan)
    cg.add(cf.function)
    text = cg.dump()
    block = _config_block(config)
    expect(block in text, f"CONFIG_HEAD ({CONFIG_HEAD!r})", "emit casadi's configuration functions once", cf.casadi_symbol)
    return text.replace(block, "", 1)


@dataclass(frozen=True)
class CasadiUnits:
    """casadi's C of a package split into translation units, rewritten (:func:`rewrite`).

    Parameters
    ----------
    common : str
        The common unit's casadi code: casadi's configuration functions.
    functions : dict of str to str
        Each function's casadi code, by the function's manifest name, in header order.
    sizes : dict of str to WorkSizes
        The work sizes by casadi symbol.
    prototypes : list of str
        Declarations of every function casadi exports (the common unit's first), for the header.
    """

    common: str
    functions: dict[str, str]
    sizes: dict[str, WorkSizes]
    prototypes: list[str]


def casadi_units(plan: ExportPlan) -> CasadiUnits:
    """casadi's C for a plan as one common unit and one unit per function, each rewritten by :func:`rewrite`.

    One translation unit per function: ``make -j`` compiles them in parallel, each is compiled
    once for both libraries, and a controller can build only the functions it calls
    (bench/reports/cbuild.md measures the build against the old one-file layout).

    Parameters
    ----------
    plan : ExportPlan
        The export plan.

    Returns
    -------
    CasadiUnits
        The units' rewritten C, work sizes and exported prototypes.
    """
    config = config_code(plan)
    common, _, protos = rewrite(replace(plan, functions=()), config)
    units, sizes = {}, {}
    for cf in plan.functions:
        one = replace(plan, functions=(cf,))
        units[cf.name], sz, p = rewrite(one, function_code(plan, cf, config))
        sizes.update(sz)
        protos += p
    return CasadiUnits(common, units, sizes, protos)


def rewrite(plan: ExportPlan, text: str) -> tuple[str, dict[str, WorkSizes], list[str]]:
    """casadi's C made warning-free and NULL-checked once per input; its work sizes; its exported prototypes.

    Parameters
    ----------
    plan : ExportPlan
        The export plan.
    text : str
        casadi's generated C (:func:`casadi_code`).

    Returns
    -------
    source : str
        The rewritten C, ending in a newline.
    sizes : dict of str to WorkSizes
        The work sizes by casadi symbol.
    prototypes : list of str
        The exported functions' declarations.
    """
    sizes = work_sizes(plan, text)
    text = read_inputs_unconditionally(plan, text, sizes)
    lines = single_precision(plan, silence_unused_parameters(static_helpers(text.splitlines())))
    return "\n".join(lines).rstrip() + "\n", sizes, prototypes(plan, lines)
