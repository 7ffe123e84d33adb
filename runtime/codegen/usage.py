"""The C package's example program, Makefile and README: how to build, run and call it (text only).

In the example and the Makefile, model text reaches C only through :mod:`impulsekit.codegen.escape`
(the banner's comment lines, the units' string literals); names were checked as C identifiers by
the plan. The README is Markdown, not compiled.
"""

from __future__ import annotations

from impulsekit.codegen.ctext import WorkSizes
from impulsekit.codegen.escape import c_string_literal
from impulsekit.codegen.plan import RETURN_CODES, CArg, CFunction, ExportPlan, regenerate_command
from impulsekit.codegen.render import banner, c_real

EXAMPLE_SPEED = 0.6  # m/s, the paper's saw speed (section 4)
EXAMPLE_WORKPIECE_MASS = 0.35  # kg, the paper's soft material


def example_inputs(plan: ExportPlan, cf: CFunction) -> list[tuple[CArg, list[float]]]:
    """The example's input values: the posture, +x, the paper's speed, e = 0, the soft material.

    Parameters
    ----------
    plan : ExportPlan
        The export plan (its ``example_posture``).
    cf : CFunction
        The function the example calls.

    Returns
    -------
    list of tuple of (CArg, list of float)
        Each input with its values (column-major): ``q``/``joints`` the example posture (rad or m),
        ``direction`` +x, ``speed`` 0.6 m/s, ``velocity`` 0.6 m/s along +x,
        ``workpiece_inverse_mass`` 1/0.35 kg^-1, ``qd`` 0.5 each, ``p`` the parameters' defaults; anything else zero.
    """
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
        elif a.name == "p" and len(plan.parameters) == a.size:  # a parametric model: the spec's values
            v = [d for _, d, _ in plan.parameters]
        else:  # restitution, object_velocity, qdd, tau, anything new: zero
            v = [0.0] * a.size
        out.append((a, v))
    return out


def _c_double(x: float, real: str = "double") -> str:
    if real == "float":
        return c_real(x, real)
    r = repr(float(x))
    return r if ("." in r or "e" in r or "n" in r) else r + ".0"


def render_example(plan: ExportPlan) -> str:
    """The package's ``example.c``: every exported function at one posture (the impulse first).

    Parameters
    ----------
    plan : ExportPlan
        The export plan.

    Returns
    -------
    str
        The program's text; it takes an optional posture on its command line.
    """
    p, P, real = plan.prefix, plan.macro, plan.real
    lit = lambda x: _c_double(x, real)  # noqa: E731
    shown = "(double)" if real != "double" else ""  # printf's %g takes a double
    posture_input = next((a for cf in plan.functions for a in cf.inputs if a.name in ("q", "joints")), None)
    n_post = posture_input.size if posture_input else 0
    L = banner(plan, "example: every exported function at one posture (the impulse first)")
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
        f"static void print_array(const char *function, const char *output, const {real} *v, int n, const char *unit) {{",
        "  int i;",
        '  printf("%s.%s =", function, output);',
        f'  for (i = 0; i < n; ++i) printf(" %.{17 if real == "double" else 9}g", {shown}v[i]);',
        '  printf("  [%s]\\n", unit);',
        "}",
        "",
        "int main(int argc, char **argv) {",
        f"  static {real} work[{P}_WORK_MAX + 1];  /* one scratch array serves every function */",
        f"  {real} posture[{max(1, n_post)}] = {{{', '.join(lit(x) for x in plan.example_posture[:n_post]) or lit(0.0)}}};",
        "  int i;",
        f"  if (argc != 1 && argc != {n_post + 1}) {{",
        f'    fprintf(stderr, "usage: %s [q_1 ... q_{n_post}]\\n", argv[0]);',
        "    return 2;",
        "  }",
        f"  for (i = 1; i < argc && i <= {n_post}; ++i) {{",
        "    char *end;",
        "    posture[i - 1] = strtod(argv[i], &end);" if real == "double" else f"    posture[i - 1] = ({real})strtod(argv[i], &end);",
        "    if (*end != '\\0' || end == argv[i]) {",
        '      fprintf(stderr, "%s: not a number: %s\\n", argv[0], argv[i]);',
        "      return 2;",
        "    }",
        "  }",
        f"  printf({c_string_literal(f'{plan.model} (prefix {p}, spec %.12s...) at posture [')}, {p}_spec_sha256());",
    ]
    L += [
        f"  for (i = 0; i < {n_post}; ++i) printf(\"%s%g\", i ? \", \" : \"\", {shown}posture[i]);",
        '  printf("] rad or m\\n");',
    ]
    for cf in plan.functions:
        L += ["  {"]
        for a, v in example_inputs(plan, cf):
            if a.name in ("q", "joints") and a.size == n_post:
                continue
            if a.scalar:
                L.append(f"    const {real} {a.name} = {lit(v[0])};")
            else:
                L.append(f"    const {real} {a.name}[{a.size}] = {{{', '.join(lit(x) for x in v)}}};")
        for a in cf.outputs:
            L.append(f"    {real} {a.name}[{a.size}];")
        call_args = []
        for a in cf.inputs:
            call_args.append("posture" if a.name in ("q", "joints") and a.size == n_post else a.name)
        call_args += [a.name for a in cf.outputs] + ["work"]
        if plan.checks:  # the return code says why
            L.append(f"    int rc = {cf.symbol}({', '.join(call_args)});")
            L.append("    if (rc != 0) {")
            L.append(f'      fprintf(stderr, "{cf.symbol} failed: return code %d\\n", rc);')
        else:
            L.append(f"    if ({cf.symbol}({', '.join(call_args)}) != 0) {{")
            L.append(f'      fprintf(stderr, "{cf.symbol} failed\\n");')
        L.append("      return 1;")
        L.append("    }")
        if cf.name == "impulse":
            L.append(
                '    printf("impulse F_imp = %.6g N s (direction +x, speed %g m/s, e = %g, workpiece %g kg); arm effective mass %.6g kg\\n", '
                + ("impulse[0], speed, restitution, 1.0 / workpiece_inverse_mass, 1.0 / mobility[0]);" if real == "double" else
                   "(double)impulse[0], (double)speed, (double)restitution, 1.0 / (double)workpiece_inverse_mass, 1.0 / (double)mobility[0]);")
            )
        for a in cf.outputs:
            unit = c_string_literal(a.unit, f"functions.{cf.name}.{a.name}.unit")
            L.append(f'    print_array("{cf.name}", "{a.name}", {a.name}, {a.size}, {unit});')
        L.append("  }")
    L += ["  return 0;", "}", ""]
    return "\n".join(L)


def render_makefile(plan: ExportPlan) -> str:
    """The package's ``Makefile``: ``lib<prefix>.a``, ``lib<prefix>.so``, the example, and each function alone.

    One object per translation unit, compiled once with ``-fPIC`` for both libraries (``make -j``
    compiles the units in parallel); ``make <function>`` builds ``lib<prefix>_<function>.a`` from
    the common unit and that function's unit only.

    Parameters
    ----------
    plan : ExportPlan
        The export plan.

    Returns
    -------
    str
        The Makefile's text.
    """
    p = plan.prefix
    names = [cf.name for cf in plan.functions]
    L = banner(plan, "builds lib" + p + ".a, lib" + p + ".so, the example, or one function's library", style="make")
    L += [
        "#",
        "#   make -j2             # static and shared library, example program (one object per unit, compiled in parallel;",
        "#                        # a bare-metal CC, e.g. arm-none-eabi-gcc, builds the static library alone)",
        '#   make CFLAGS="-O3"    # any flags; the code is C99 and clean under -std=c99 -pedantic -Wall -Wextra -Werror',
        "#   make run             # build and run the example",
        f"#   make {names[0]:<15} # lib{p}_{names[0]}.a: one function alone (its unit and {p}.c), for a controller that needs only it",
        "#",
        "# Every object is compiled with -fPIC once and serves both libraries.",
        "",
        "CC ?= cc",
        "AR ?= ar",
        "CFLAGS ?= -O2 -std=c99 -pedantic -Wall -Wextra",
        "LDLIBS = -lm",
        "",
        f"NAME = {p}",
        "FUNCTIONS = " + " ".join(names),
        "OBJECTS = $(NAME).o" + "".join(f" $(NAME)_{n}.o" for n in names),
        "",
        ".PHONY: all run clean $(FUNCTIONS)",
        "",
        "# a bare-metal cross compiler (arm-none-eabi-gcc and the like) builds the static library alone:",
        "# the shared library and the example need an operating system's C library to link",
        "TARGET := $(shell $(CC) -dumpmachine 2>/dev/null)",
        "ifneq ($(filter %-none-eabi %-none-eabihf %-elf,$(TARGET)),)",
        "all: lib$(NAME).a",
        "else",
        "all: lib$(NAME).a lib$(NAME).so example",
        "endif",
        "",
    ]
    for unit in ["$(NAME)"] + [f"$(NAME)_{n}" for n in names]:
        L += [f"{unit}.o: {unit}.c $(NAME).h", f"\t$(CC) $(CPPFLAGS) $(CFLAGS) -fPIC -c {unit}.c -o $@", ""]
    L += [
        "lib$(NAME).a: $(OBJECTS)",
        "\t$(AR) rcs $@ $(OBJECTS)",
        "",
        "lib$(NAME).so: $(OBJECTS)",
        "\t$(CC) $(CFLAGS) $(LDFLAGS) -shared -o $@ $(OBJECTS) $(LDLIBS)",
        "",
    ]
    for n in names:
        L += [f"{n}: lib$(NAME)_{n}.a", "", f"lib$(NAME)_{n}.a: $(NAME).o $(NAME)_{n}.o", f"\t$(AR) rcs $@ $(NAME).o $(NAME)_{n}.o", ""]
    L += [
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
        "\trm -f $(OBJECTS) lib$(NAME).a lib$(NAME).so" + "".join(f" lib$(NAME)_{n}.a" for n in names) + " example.o example",
        "",
    ]
    return "\n".join(L)


def render_readme(plan: ExportPlan, sizes: dict[str, WorkSizes]) -> str:
    """The package's ``README.md``: how to build, run and call the exported functions.

    Parameters
    ----------
    plan : ExportPlan
        The export plan.
    sizes : dict of str to WorkSizes
        The work sizes by casadi symbol.

    Returns
    -------
    str
        The README's Markdown text.
    """
    p, P = plan.prefix, plan.macro
    L = [
        f"# `{p}`: C code of the impulsekit model `{plan.model}`",
        "",
        f"Generated by `impulsekit {plan.origin}` (do not edit). Regenerate with",
        "",
        "```",
        regenerate_command(plan),
        "```",
        "",
        f"Model `{plan.model}`, spec sha256 `{plan.spec_sha256}`; {'planar' if plan.planar else 'spatial'}, "
        f"{'closed chain' if plan.closed else 'serial'}, {len(plan.joints)} joints ({', '.join(plan.joints)}), "
        f"independent: {', '.join(plan.independent)}.",
        "",
        "| file | what |",
        "|---|---|",
        f"| `{p}.h` | the API: one documented function per quantity, sizes, conventions |",
        f"| `{p}_<function>.c` | one per function: casadi's generated code of it and its typed wrapper (C99, libm only) |",
        f"| `{p}.c` | what every function shares: the joint names, the spec hash, casadi's configuration functions |",
        "| `example.c` | prints every function's outputs at one posture, the impulse first |",
        f"| `Makefile` | `lib{p}.a`, `lib{p}.so`, `example`; `make <function>`: `lib{p}_<function>.a` alone |",
        "| `export.json` | what was exported: prefix, functions, file hashes |",
        "",
        "## Build and run",
        "",
        "```",
        "make -j2         # CC, CFLAGS, LDFLAGS as usual; default CFLAGS: -O2 -std=c99 -pedantic -Wall -Wextra",
        "./example        # or ./example q1 ... qn",
        f"cc -O2 -c controller.c && cc controller.o lib{p}.a -lm   # in your controller",
        "```",
        "",
        f"Each function is its own translation unit, so `make -j` compiles them in parallel. A controller that calls "
        f"only some functions can build just those: `make {plan.functions[0].name}` makes `lib{p}_{plan.functions[0].name}.a` "
        f"(that function's unit and `{p}.c`) without compiling the others; link it as `lib{p}.a` above.",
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
        real = plan.real
        lit = (lambda x: f"{x}f") if real == "float" else str  # noqa: E731
        L += [
            f"{real} q[{n_q}] = {{{posture}}}, n[{plan.task_dim}] = {{1, 0{', 0' if plan.task_dim == 3 else ''}}};"
            if real == "double" else
            f"{real} q[{n_q}] = {{{', '.join(f'{x:.6g}f' for x in plan.example_posture[:n_q])}}}, n[{plan.task_dim}] = {{1, 0{', 0' if plan.task_dim == 3 else ''}}};",
            f"{real} impulse, mobility;",
            f"{p}_impulse(q, n, {lit('0.6')} /* m/s */, {lit('0.0')} /* e */, {lit('1.0')} / {lit('0.35')} /* 1/kg */, &impulse, &mobility, "
            + ("work);" if plan.caller_work else "NULL);"),
        ]
    else:
        L.append(f"/* see {p}.h for each function's arguments */")
    L += [
        "```",
        "",
        "- Every array is dense and column-major (CasADi's layout): element (i, j) of an r x c argument is at `i + j*r`.",
    ]
    if plan.checks:
        L += [
            "- Checked (`--checks`): every function returns "
            + ", ".join(f"`{P}_{name}` ({value})" for name, value, _ in RETURN_CODES)
            + "; codes 1 to 3 write nothing. A NULL vector input is refused; an output pointer may be NULL (not written). "
            "Outputs may alias inputs (the inputs are copied first). See the header for each code's meaning.",
        ]
    else:
        L += [
            "- Scalar inputs are passed by value, everything else by pointer; an output pointer may be NULL (not written), a NULL vector input reads as zeros.",
        ]
    work_note = "required: casadi's intermediates live there (`--work caller`)" if plan.caller_work else (
        f"currently {max((s.sz_w for s in sizes.values()), default=0)}, so NULL is fine")
    L += [
        f"- `work`: caller-owned scratch of `{P}_<FUNCTION>_WORK` {plan.real}s (`{P}_WORK_MAX` covers all; {work_note}).",
        "- No allocation, no state, no writable global data: every function is re-entrant and thread-safe.",
        f"- Every external symbol starts with `{p}_`: several models link into one program (export each with its own `--prefix`).",
    ]
    if plan.real == "float":
        L.append("- Single precision (`--precision float`): build with `-fno-math-errno` (newlib's `sqrtf` otherwise sets errno "
                 "instead of being one `vsqrt`); each function's measured error against double is in the header.")
    if not plan.checks:
        L.append("- No input checks: at a kinematic singularity the mobility is 0 and the rigid-wall impulse is not finite.")
    L += [
        "- `<name>_casadi` functions expose the same code in the CasADi calling convention (for `casadi.external`).",
    ]
    L.append(f"- Cross compilers: `make CC=arm-none-eabi-gcc AR=arm-none-eabi-ar` builds `lib{p}.a` alone for a bare-metal "
             "target (`-dumpmachine` ending in `-none-eabi`, `-none-eabihf` or `-elf`; the shared library and the example need "
             "an operating system's C library).")
    L += [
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
    names = {cf.name for cf in plan.functions}
    if {"cutting_dynamics", "contact_velocity"} <= names:
        L += _tracking(p, plan)
    return "\n".join(L)


def _tracking(p: str, plan) -> list[str]:
    """How a controller tracks a stroke of `impulsekit trajectory` with the exported functions."""
    q = "joints" if plan.closed else "q"
    return [
        "## Tracking a stroke from `impulsekit trajectory`",
        "",
        f"`impulsekit trajectory {plan.model} ... --out DIR` writes `{plan.model}_trajectory.csv`: per knot `time_s`, every joint "
        "`q:<joint>`, the independent joints' `qd:`, `qdd:` and `tau:` columns, `speed_m_s`, `impulse_N_s` and `cutting_force_N` "
        "(the F_c the torques include). Between knots q'' is linear in time: interpolate `qdd` linearly and integrate `qd` and `q` "
        "from the knot before (a cubic), which is the optimiser's own transcription. At each control step, with the reference "
        "(q_r, q'_r, q''_r, F_c) and the measured (q, q'):",
        "",
        "```c",
        "/* computed torque: feed-forward inverse dynamics with the cutting load at a corrected acceleration */",
        "for (i = 0; i < n; ++i) a[i] = qdd_r[i] + kp[i] * (q_r[i] - q[i]) + kd[i] * (qd_r[i] - qd[i]);",
        f"{p}_cutting_dynamics({q}, qd, a, n_dir, F_c, tau, NULL);      /* tau = I* a + q'^T P* q' + gravity + G^T F_c n */",
        f"{p}_contact_velocity({q}, qd, v_contact, drift, NULL);        /* check the saw's speed along n: n . v_contact */",
        "```",
        "",
        f"- `{p}_gravity` alone is the holding torque (the stroke's start at rest); `{p}_inverse_dynamics` is `cutting_dynamics` with F_c = 0.",
        "- A task-space tracker uses x'' = G q'' + drift: `contact_jacobian` for G and `contact_velocity`'s `drift` (q'^T H q', the "
        "Jacobian's rate times q').",
        "- The torques are the independent joints' (their order in the CSV and in `tau`); at the knots they equal the CSV's `tau` columns.",
    ] + ([f"- A closed chain's functions take every joint (`joints`): assemble the dependent ones from the independent ones "
          f"(`{p}_closure`'s residual, Newton on the dependent joints) or read them from the CSV's `q:` columns; the "
          "dependent joints are passive in this model (the torques act on the independent joints)."] if plan.closed else []) + [""]

