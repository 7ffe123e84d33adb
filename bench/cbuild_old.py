"""The C package's layout before one translation unit per function, kept for bench/bench_cbuild.py only.

One source ``<prefix>.c`` holding every function (casadi's code generator fed all of them at
once) and a Makefile that compiles it twice, once for the static library and once with
``-fPIC`` for the shared one. The header, example and casadi rewrites are the library's own
(:mod:`impulsekit.codegen`); only the source and the Makefile are the old ones.
"""

from __future__ import annotations

import casadi as ca

from impulsekit.codegen.ctext import casadi_code, rewrite
from impulsekit.codegen.plan import ExportPlan
from impulsekit.codegen.render import _signature, banner, c_string, render_header
from impulsekit.codegen.usage import render_example


def _source(plan: ExportPlan, casadi_c: str, sizes) -> str:
    p = plan.prefix
    L = banner(plan, "casadi-generated functions of the model and their typed wrappers (C99, libm only)")
    L += ["", f'#include "{p}.h"', "", f"/* casadi {ca.__version__}'s code of every function */", casadi_c.rstrip(), ""]
    L += [f"const char *{p}_joint_name(int i) {{", "  switch (i) {"]
    L += [f'    case {i}: return "{c_string(j)}";' for i, j in enumerate(plan.joints)]
    L += ["    default: return 0;", "  }", "}", "", f"const char *{p}_spec_sha256(void) {{", f"  return {plan.macro}_SPEC_SHA256;", "}"]
    for cf in plan.functions:
        sz = sizes[cf.casadi_symbol]
        L += ["", _signature(cf) + " {", f"  const double *arg[{max(1, sz.sz_arg)}];", f"  double *res[{max(1, sz.sz_res)}];"]
        L += [f"  arg[{k}] = {'&' if a.scalar else ''}{a.name};" for k, a in enumerate(cf.inputs)]
        L += [f"  res[{k}] = {a.name};" for k, a in enumerate(cf.outputs)]
        L += [f"  return {cf.casadi_symbol}(arg, res, 0, work, 0);", "}", ""]
        L += [f"int {cf.symbol}_work_size(void) {{", f"  return {cf.macro}_WORK;", "}"]
    return "\n".join(L) + "\n"


MAKEFILE = """CC ?= cc
AR ?= ar
CFLAGS ?= -O2 -std=c99 -pedantic -Wall -Wextra
LDLIBS = -lm
NAME = {p}

all: lib$(NAME).a lib$(NAME).so example

$(NAME).o: $(NAME).c $(NAME).h
\t$(CC) $(CPPFLAGS) $(CFLAGS) -c $(NAME).c -o $@

$(NAME).pic.o: $(NAME).c $(NAME).h
\t$(CC) $(CPPFLAGS) $(CFLAGS) -fPIC -c $(NAME).c -o $@

lib$(NAME).a: $(NAME).o
\t$(AR) rcs $@ $(NAME).o

lib$(NAME).so: $(NAME).pic.o
\t$(CC) $(CFLAGS) $(LDFLAGS) -shared -o $@ $(NAME).pic.o $(LDLIBS)

example.o: example.c $(NAME).h
\t$(CC) $(CPPFLAGS) $(CFLAGS) -c example.c -o $@

example: example.o lib$(NAME).a
\t$(CC) $(CFLAGS) $(LDFLAGS) -o $@ example.o lib$(NAME).a $(LDLIBS)
"""


def render_old(plan: ExportPlan) -> dict[str, str]:
    """The old layout's files (header, one source, example, Makefile) for ``plan``.

    Parameters
    ----------
    plan : ExportPlan
        The export plan.

    Returns
    -------
    dict of str to str
        File name to text.
    """
    casadi_c, sizes, protos = rewrite(plan, casadi_code(plan))
    return {
        f"{plan.prefix}.h": render_header(plan, sizes, protos),
        f"{plan.prefix}.c": _source(plan, casadi_c, sizes),
        "example.c": render_example(plan),
        "Makefile": MAKEFILE.replace("{p}", plan.prefix),
    }
