"""The C export plan: which functions, their C names, signatures and units, validated (no C text yet).

:func:`plan_export` turns a :class:`impulsekit.core.artifact.ModelArtifact` and an export request
(prefix, functions) into an :class:`ExportPlan`: plain data plus each function renamed for C and
made dense. Every rendering stage works from the plan alone.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import casadi as ca

from impulsekit.codegen.escape import c_identifier, c_string_literal, shown
from impulsekit.core.artifact import ModelArtifact
from impulsekit.core.errors import ExportError

PRECISIONS = ("double", "float")
"""The C types a package may compute in (``--precision``)."""

RETURN_CODES = (
    ("OK", 0, "success: every output written"),
    ("ERR_NULL", 1, "a required input pointer (or a work array the function needs) is NULL; nothing written"),
    ("ERR_INPUT", 2, "an input is NaN or infinite, or outside its domain (zero direction, speed or 1/M_c negative, "
                     "e outside [0, 1]); nothing written"),
    ("ERR_LIMITS", 3, "the posture is outside the joint limits (by more than LIMIT_TOLERANCE); nothing written"),
    ("ERR_SINGULAR", 4, "the arm is singular along n (mobility * total mass * 1e10 <= 1, the runtime's rule): "
                        "outputs written, the rigid-wall impulse is not finite"),
    ("ERR_OUTPUT", 5, "an output came out NaN or infinite (e.g. a closed chain at a singular closure); outputs written"),
)
"""The checked API's return codes (``--checks``): ``<PREFIX>_<NAME>``, value, meaning."""

LIMIT_TOLERANCE = 1e-6
"""How far (rad or m) a checked posture may pass a limit: the runtime's ``impulsekit.limits.LIMIT_TOLERANCE``."""
FULL_TURN_TOLERANCE = 1e-4
"""A joint whose range spans 2 pi minus this is a full-turn joint, never checked (as the runtime's)."""
SINGULAR_RATIO = 1e10
"""The runtime's ``impulsekit.impulse.SINGULAR_RATIO``: singular when mobility * total mass * this <= 1."""

ORIGINS = ("derive", "export-c")
"""The commands that make a C package: ``impulsekit derive`` (beside a model) or ``impulsekit export-c``."""

STEP = "step"
"""The combined controller step's function name (``export-c --step``, :mod:`impulsekit.codegen.step`)."""

EXTRA_NAMES = ("spatial_jacobian", "coriolis")
"""The functions ``export-c --extra`` builds at export (:mod:`impulsekit.codegen.extras`)."""

ORDER = (
    STEP,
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
    "spatial_jacobian",
    "coriolis",
    "contact_hessian",
    "contact_orientation",
    "body_positions",
    "closure",
    "joint_kic",
)
"""Header order: what a controller reaches for first. Functions not listed follow, sorted."""

RESERVED_ARGS = frozenset({"arg", "res", "work"})  # local names inside the typed wrappers
RESERVED_FUNCTIONS = frozenset({"joint_name", "spec_sha256", "rt_eval", "rt_key", "rt_n_functions", "runtime", "all", "run", "clean", "example"})
"""Function names whose C symbols, source files (``<prefix>_<name>.c``) or Makefile targets the package (or the
compiled runtime's batch file ``<prefix>_runtime.c``) uses itself."""
MAX_PREFIX = 48
SHA256 = re.compile(r"[0-9a-f]{64}")
"""A spec hash as the C package carries it (``<PREFIX>_SPEC_SHA256``): 64 lowercase hex digits."""


# ----------------------------------------------------------------------------- plan


@dataclass(frozen=True)
class CArg:
    """One input or output of an exported function: dense, column-major, ``rows x cols`` doubles.

    Parameters
    ----------
    name : str
        The argument's name (a C identifier).
    rows, cols : int
        Its shape.
    unit : str
        Its unit (e.g. ``"N s"``; several joined by ``", "`` when they differ by joint).
    """

    name: str
    rows: int
    cols: int
    unit: str

    @property
    def size(self) -> int:
        """The number of doubles, ``rows * cols``."""
        return self.rows * self.cols

    @property
    def scalar(self) -> bool:
        """True when the argument is one double."""
        return self.size == 1

    @property
    def shape(self) -> str:
        """The shape as the header shows it: ``"scalar"``, ``"[rows]"`` or ``"[rowsxcols]"``."""
        if self.scalar:
            return "scalar"
        if self.cols == 1:
            return f"[{self.rows}]"
        return f"[{self.rows}x{self.cols}]"


@dataclass(frozen=True)
class CFunction:
    """An exported function: its manifest name, its C names and its casadi function (renamed, dense).

    Parameters
    ----------
    name : str
        The function's name in the manifest (e.g. ``impulse``).
    symbol : str
        The typed API's C symbol, ``<prefix>_<name>``.
    casadi_symbol : str
        The C symbol in casadi's calling convention, ``<prefix>_<name>_casadi``.
    macro : str
        The macro prefix, ``<PREFIX>_<NAME>``.
    description : str
        One line describing the function.
    inputs, outputs : tuple of CArg
        Its arguments, in order.
    instructions : int
        The casadi function's instruction count.
    function : casadi.Function
        The function renamed to ``casadi_symbol``, with dense outputs.
    """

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
    """Everything :func:`render` needs: validated names, signatures and the model's facts.

    Parameters
    ----------
    model : str
        The model's name.
    prefix : str
        Prefix of every external C symbol.
    macro : str
        ``prefix.upper()``, the prefix of the header's macros.
    spec_sha256 : str
        sha256 of the model's spec.
    tools : dict
        Versions of the tools that made the model.
    planar : bool
        The model moves in the x-y plane.
    closed : bool
        The model has closure constraints.
    joints : tuple of str
        Every joint's name.
    joint_types : tuple of str
        ``"revolute"`` or ``"prismatic"`` per joint.
    independent : tuple of str
        The independent joints.
    task_dim : int
        2 (planar) or 3 (spatial).
    example_posture : tuple of float
        The posture the example program evaluates, rad or m (every joint).
    functions : tuple of CFunction
        The exported functions, in header order.
    complete : bool
        Every function of the manifest is exported.
    origin : str, optional
        The command that made the package, one of :data:`ORIGINS`.
    precision : {"double", "float"}, optional
        The C type of every real (``casadi_real``), its literals and libm calls (``sinf`` in float).
    checks : bool, optional
        The typed API checks its inputs and returns the codes of :data:`RETURN_CODES`
        (otherwise it returns 0 and checks nothing, the default).
    limits : tuple of tuple of float, optional
        ``(lower, upper)`` of every joint, rad or m (``+-inf`` unlimited): what ``checks`` enforces.
    total_mass : float, optional
        The sum of the link masses, kg: the scale of the singularity check.
    loop : bool, optional
        The package holds the fixed-step loop example ``loop.c`` (:mod:`impulsekit.codegen.loop`, ``--loop``).
    caller_work : bool, optional
        casadi's intermediate values live in the caller's ``work`` array instead of on the stack
        (casadi's ``avoid_stack``; ``--work caller``): the header sizes ``work``, the stack stays small.
    notes : dict, optional
        What was measured of the package at export (:mod:`impulsekit.codegen.measure`), by function
        name, each a list of comment lines for the header; empty when nothing was measured.
    parameters : tuple of (str, float, str), optional
        A parametric model's parameters (every function's input ``p``): name, default, unit.
    """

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
    origin: str = "export-c"  # the command that made the package, one of ORIGINS
    precision: str = "double"  # one of PRECISIONS
    checks: bool = False  # the typed API checks its inputs (RETURN_CODES)
    limits: tuple[tuple[float, float], ...] = ()
    total_mass: float = 1.0
    caller_work: bool = False  # casadi's avoid_stack: intermediates in the caller's work array
    loop: bool = False  # the package holds loop.c (codegen.loop)
    notes: dict = field(default_factory=dict, compare=False)

    parameters: tuple[tuple[str, float, str], ...] = ()  # a parametric model's p: name, default, unit

    @property
    def real(self) -> str:
        """The C type of every real: ``"double"`` or ``"float"``."""
        return self.precision

    @property
    def default(self) -> bool:
        """The package is the default one (double, unchecked): the bytes ``impulsekit derive`` writes."""
        return self.precision == "double" and not self.checks and not self.notes

    @property
    def function_names(self) -> list[str]:
        """The exported functions' manifest names, in header order."""
        return [f.name for f in self.functions]


def regenerate_command(plan: ExportPlan) -> str:
    """The command that makes this package again: the one that made it (its :attr:`ExportPlan.origin`).

    Parameters
    ----------
    plan : ExportPlan
        The package's plan.

    Returns
    -------
    str
        A command line with ``SPEC``/``DIR`` placeholders.
    """
    if plan.origin == "derive":
        return "impulsekit derive SPEC --out DIR"
    extras = [n for n in plan.function_names if n in EXTRA_NAMES]
    names = [n for n in plan.function_names if n != STEP and n not in EXTRA_NAMES]
    flag = "" if plan.complete else f" --functions {' '.join(names)}"
    if STEP in plan.function_names:
        flag += " --step"
    if extras:
        flag += f" --extra {' '.join(extras)}"
    if plan.precision != "double":
        flag += f" --precision {plan.precision}"
    if plan.checks:
        flag += " --checks"
    if plan.caller_work:
        flag += " --work caller"
    if plan.loop:
        flag += " --loop"
    return f"impulsekit export-c {plan.model} --out DIR --prefix {plan.prefix}{flag}"


def check_prefix(prefix: str) -> str:
    """A symbol prefix must be a C identifier that cannot collide with the C library or casadi.

    Parameters
    ----------
    prefix : str
        The requested prefix.

    Returns
    -------
    str
        ``prefix``, unchanged.

    Raises
    ------
    ExportError
        Not a C identifier, a C keyword, starting with ``casadi``, ``example`` (the example
        program's file name) or longer than :data:`MAX_PREFIX`.
    """
    c_identifier(prefix, "--prefix")  # the prefix names files too: <prefix>.h, <prefix>_<function>.c
    if prefix.lower().startswith("casadi"):
        raise ExportError(f"--prefix: expected a prefix that does not start with 'casadi' (casadi's own symbols), got {prefix!r}")
    if prefix == "example":
        raise ExportError("--prefix: expected a prefix other than 'example' (the package's example program is example.c), got 'example'")
    if len(prefix) > MAX_PREFIX:
        raise ExportError(f"--prefix: expected at most {MAX_PREFIX} characters, got {len(prefix)}")
    return prefix


def ordered_functions(names) -> list[str]:
    """Function names in header order: those of :data:`ORDER` first, in its order, then the rest sorted.

    Parameters
    ----------
    names : iterable of str
        Function names.

    Returns
    -------
    list of str
        The names, ordered.
    """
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


def _example_posture(art: ModelArtifact) -> tuple[float, ...]:
    """The example's posture: a closed chain's assembled reference; else, across the joint ranges, the
    first of :data:`EXAMPLE_FRACTIONS` at which the arm can move along +x (a stretched arm cannot)."""
    if art.reference is not None and len(art.reference) == len(art.joints):
        return tuple(art.reference)
    ranges = [(lo, hi) if math.isfinite(lo) and math.isfinite(hi) else (-math.pi, math.pi) for lo, hi in art.limits]
    candidates = [tuple(lo + t * (hi - lo) for lo, hi in ranges) for t in EXAMPLE_FRACTIONS]
    f = art.functions.get("effective_mass")
    if f is None or [f.name_in(i) for i in range(f.n_in())] != ["q", "direction"]:
        return candidates[0]
    n = [1.0] + [0.0] * (art.task_dim - 1)
    for cand in candidates:
        mobility = float(f(q=ca.DM(cand), direction=ca.DM(n))["mobility"])
        if math.isfinite(mobility) and mobility * art.total_mass >= EXAMPLE_MOBILITY:
            return cand
    return candidates[0]


def _chosen(art: ModelArtifact, functions) -> list[str]:
    """The requested function names in header order (default: all), each once, all known."""
    available = ordered_functions(art.functions)
    if functions is None:
        return available
    wanted = list(dict.fromkeys(functions))
    unknown = [n for n in wanted if n not in art.functions]
    if unknown:
        raise ExportError(
            f"--functions: expected names from the manifest of {art.name} ({', '.join(available)}), got {', '.join(map(repr, unknown))}"
        )
    if not wanted:
        raise ExportError("--functions: expected at least one function name, got none")
    return ordered_functions(wanted)


def _c_function(art: ModelArtifact, name: str, prefix: str, symbols: dict[str, str]) -> CFunction:
    """One function's C names and dense casadi function; ``symbols`` collects the C symbols taken so far."""
    f = art.functions[name]
    units = art.units.get(name, {})
    ins = tuple(CArg(f.name_in(k), *f.size_in(k), _unit_text(units.get(f.name_in(k), ""))) for k in range(f.n_in()))
    outs = tuple(CArg(f.name_out(k), *f.size_out(k), _unit_text(units.get(f.name_out(k), ""))) for k in range(f.n_out()))
    where = f"{art.source}: functions.{shown(name)[1:-1]}"
    c_identifier(name, where)  # names a C symbol, a file <prefix>_<name>.c and a Makefile target
    if name in RESERVED_FUNCTIONS or name.startswith("casadi"):
        raise ExportError(f"{where}: expected a function name that is not one of {', '.join(sorted(RESERVED_FUNCTIONS))} or casadi*, got {name!r}")
    names = [a.name for a in ins + outs]
    for n in names:
        c_identifier(n, f"{where}: argument")
    bad = [n for n in names if n in RESERVED_ARGS]
    if bad or len(set(names)) != len(names):
        raise ExportError(f"{where}: expected distinct C identifiers as argument names, not {', '.join(sorted(RESERVED_ARGS))}, got {names}")
    for a in ins + outs:  # the example program prints each unit from a string literal
        c_string_literal(a.unit, f"{where}.{a.name}.unit")
    symbol = f"{prefix}_{name}"
    for s in (symbol, f"{symbol}_casadi", f"{symbol}_work_size"):
        if s in symbols:
            raise ExportError(f"--prefix {prefix}: C symbol {s} of {name} collides with one of {symbols[s]}")
        symbols[s] = name
    # dense outputs: a controller gets full column-major arrays, as the runtime returns them; no cse
    # here: every function derive writes (and the loader accepts) is already built with it
    sx_in = f.sx_in()
    g = ca.Function(f"{symbol}_casadi", sx_in, [ca.densify(y) for y in f.call(sx_in)], [a.name for a in ins], [a.name for a in outs])
    macro = f"{prefix.upper()}_{name.upper()}"
    return CFunction(name, symbol, f"{symbol}_casadi", macro, art.descriptions.get(name, ""), ins, outs, int(g.n_instructions()), g)


def plan_export(
    art: ModelArtifact,
    prefix: str | None = None,
    functions=None,
    origin: str = "export-c",
    precision: str = "double",
    checks: bool = False,
    caller_work: bool = False,
) -> ExportPlan:
    """Validate the export request and fix every C name and signature.

    Parameters
    ----------
    art : ModelArtifact
        The model in memory (:class:`impulsekit.core.artifact.ModelArtifact`).
    prefix : str, optional
        Prefix of every external symbol (default: the model's name).
    functions : iterable of str, optional
        Names of the functions to export (default: every function of the model).
    origin : str, optional
        The command that makes the package (one of :data:`ORIGINS`), named in its banners.
    precision : {"double", "float"}, optional
        The C type of every real (default double).
    checks : bool, optional
        The typed API checks its inputs and returns :data:`RETURN_CODES` (default: no checks).
    caller_work : bool, optional
        Intermediates in the caller's work array, not on the stack (default: on the stack).

    Returns
    -------
    ExportPlan
        The validated plan, each function renamed for C and made dense.

    Raises
    ------
    ExportError
        A bad prefix, an unknown or empty function list, a function or argument name that is not a
        usable C identifier, or colliding C symbols.
    ValueError
        ``origin`` is not one of :data:`ORIGINS`.
    """
    if origin not in ORIGINS:
        raise ValueError(f"origin: expected one of {ORIGINS}, got {origin!r}")
    if precision not in PRECISIONS:
        raise ExportError(f"--precision: expected one of {', '.join(PRECISIONS)}, got {shown(precision)}")
    c_identifier(art.name, f"{art.source}: model")  # named in file names (the compiled cache) and in C text
    prefix = check_prefix(art.name if prefix is None else prefix)
    if not isinstance(art.spec_sha256, str) or not SHA256.fullmatch(art.spec_sha256):
        raise ExportError(f"{art.source}: spec_sha256: expected 64 lowercase hexadecimal digits (a sha256), got {shown(art.spec_sha256)}")
    for i, joint in enumerate(art.joints):  # <prefix>_joint_name returns each from a string literal
        c_string_literal(joint, f"{art.source}: joints[{i}]")
    chosen = _chosen(art, functions)
    symbols: dict[str, str] = {}
    cfuncs = tuple(_c_function(art, name, prefix, symbols) for name in chosen)
    return ExportPlan(
        model=art.name,
        prefix=prefix,
        macro=prefix.upper(),
        spec_sha256=art.spec_sha256,
        tools=dict(art.tools),
        planar=art.planar,
        closed=art.closed,
        joints=art.joints,
        joint_types=art.joint_types,
        independent=art.independent,
        task_dim=art.task_dim,
        example_posture=_example_posture(art),
        functions=cfuncs,
        complete=set(chosen) == set(art.functions),
        origin=origin,
        precision=precision,
        checks=bool(checks),
        caller_work=bool(caller_work),
        limits=tuple(art.limits),
        total_mass=float(art.total_mass),
        parameters=tuple(art.parameters),
    )
