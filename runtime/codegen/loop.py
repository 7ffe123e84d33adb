"""The package's fixed-step control loop example ``loop.c`` (``export-c --loop``): a simulated arm tracking a stroke.

The program reads a ``trajectory`` CSV of ``impulsekit trajectory`` (``time_s``, ``q:<joint>``,
``qd:<joint>``, ``qdd:<joint>``, ``cutting_force_N``), and runs a computed-torque controller at a
fixed rate against a simulated arm integrated with the model's own forward dynamics:

- the reference between knots is the optimiser's own transcription: q'' linear in time, q' and q
  its integrals from the knot before;
- the controller: ``a = q''_r + kp (q_r - q) + kd (q'_r - q')`` and ``tau = cutting_dynamics(q, q', a,
  n, F_c)`` (the torque with the cutting load), held over the step;
- the arm: ``I* q'' + q'^T P* q' + gravity = tau - G^T F_c n`` (``forward_dynamics`` with the load
  through ``contact_jacobian``), integrated by classical Runge-Kutta (4th order) over each step,
  starting at the first knot;
- it prints the largest joint error and contact-point error over the stroke, and exits with status
  1 when the contact error exceeds the tolerance given on its command line (default 1 mm).

Serial models only (a closed chain's functions take every joint, its controller acts on the
independent ones). Model text reaches the C only as checked identifiers and escaped literals.
"""

from __future__ import annotations

from impulsekit.codegen.escape import c_string_literal
from impulsekit.codegen.plan import ExportPlan
from impulsekit.codegen.render import banner
from impulsekit.core.errors import ExportError

LOOP_FUNCTIONS = ("cutting_dynamics", "forward_dynamics", "contact_jacobian", "contact_position")
"""What the loop calls: the controller's torque, the simulated arm, its cutting load and the contact error."""
RATE_HZ = 1000
"""The loop's default rate."""
KP, KD = 400.0, 40.0
"""The default gains (1/s^2, 1/s): a critically damped error at 20 rad/s."""


def check_loop(plan: ExportPlan) -> None:
    """A loop needs a serial model and :data:`LOOP_FUNCTIONS` in the package.

    Parameters
    ----------
    plan : ExportPlan
        The export plan.

    Raises
    ------
    ExportError
        A closed chain, or a function the loop calls is not exported.
    """
    if plan.closed:
        raise ExportError(f"--loop: expected a serial model, got the closed chain {plan.model} (not supported)")
    missing = [n for n in LOOP_FUNCTIONS if n not in plan.function_names]
    if missing:
        raise ExportError(f"--loop: the loop calls {', '.join(LOOP_FUNCTIONS)}; export {', '.join(missing)} too (--functions)")


def render_loop(plan: ExportPlan) -> str:
    """The text of ``loop.c``.

    Parameters
    ----------
    plan : ExportPlan
        The export plan (checked by :func:`check_loop`).

    Returns
    -------
    str
        The program: ``./loop STROKE.csv [nx,ny[,nz] [tolerance_m [rate_hz]]]``.
    """
    p, real = plan.prefix, plan.real
    n, m = len(plan.independent), plan.task_dim
    f = "f" if real == "float" else ""
    cols = [f"q:{j}" for j in plan.independent] + [f"qd:{j}" for j in plan.independent] + [f"qdd:{j}" for j in plan.independent]
    names = ", ".join(c_string_literal(c, "loop column") for c in cols)
    L = banner(plan, "loop: a fixed-step computed-torque loop tracking a stroke of impulsekit trajectory")
    L += [
        "",
        "/* Usage: ./loop STROKE.csv [nx,ny[,nz] [tolerance_m [rate_hz]]]",
        " *   STROKE.csv: the CSV of 'impulsekit trajectory' (time_s, q:, qd:, qdd: columns, cutting_force_N)",
 " *   n: the stroke direction (default +x), tolerance: the largest contact error allowed (default 1e-3 m),",
        f" *   rate: the loop's rate (default {RATE_HZ} Hz). Prints the largest errors; exit status 1 above the tolerance. */",
        "",
        "#include <math.h>",
        "#include <stdio.h>",
        "#include <stdlib.h>",
        "#include <string.h>",
        "",
        f'#include "{p}.h"',
        "",
        f"#define N {n}",
        f"#define M {m}",
        "#define MAX_KNOTS 100000",
        f"typedef {real} real;",
        "",
        f"static const char *const COLUMNS[3 * N] = {{{names}}};",
        "static double T[MAX_KNOTS], REF[MAX_KNOTS][3 * N], FC[MAX_KNOTS];",
        f"static real work[{plan.macro}_WORK_MAX + 1];",
        "",
        "static int read_stroke(const char *path) {",
        "  static char line[65536];",
        "  int where[3 * N], t_col = -1, f_col = -1, k = 0, i, c;",
        '  FILE *fp = fopen(path, "r");',
        '  if (!fp) { fprintf(stderr, "loop: %s: cannot open\\n", path); return -1; }',
        '  if (!fgets(line, sizeof line, fp)) { fprintf(stderr, "loop: %s: empty\\n", path); fclose(fp); return -1; }',
        "  for (i = 0; i < 3 * N; ++i) where[i] = -1;",
        "  {",
        "    char *tok = strtok(line, \",\\r\\n\");",
        "    for (c = 0; tok; ++c, tok = strtok(NULL, \",\\r\\n\")) {",
        '      if (strcmp(tok, "time_s") == 0) t_col = c;',
        '      if (strcmp(tok, "cutting_force_N") == 0) f_col = c;',
        "      for (i = 0; i < 3 * N; ++i) if (strcmp(tok, COLUMNS[i]) == 0) where[i] = c;",
        "    }",
        "  }",
        "  for (i = 0; i < 3 * N; ++i) if (where[i] < 0) { fprintf(stderr, \"loop: %s: no column %s\\n\", path, COLUMNS[i]); fclose(fp); return -1; }",
        '  if (t_col < 0) { fprintf(stderr, "loop: %s: no column time_s\\n", path); fclose(fp); return -1; }',
        "  while (k < MAX_KNOTS && fgets(line, sizeof line, fp)) {",
        "    char *s = line, *end;",
        "    for (c = 0; *s; ++c) {",
        "      double v = strtod(s, &end);",
        "      if (end == s) { fprintf(stderr, \"loop: %s: row %d: not a number\\n\", path, k + 2); fclose(fp); return -1; }",
        "      if (c == t_col) T[k] = v;",
        "      if (c == f_col) FC[k] = v;",
        "      for (i = 0; i < 3 * N; ++i) if (c == where[i]) REF[k][i] = v;",
        "      s = end;",
        "      if (*s == ',') ++s; else break;",
        "    }",
        "    if (k > 0 && !(T[k] > T[k - 1])) { fprintf(stderr, \"loop: %s: row %d: time_s does not increase\\n\", path, k + 2); fclose(fp); return -1; }",
        "    ++k;",
        "  }",
        "  fclose(fp);",
        '  if (k < 2) { fprintf(stderr, "loop: %s: expected at least 2 knots\\n", path); return -1; }',
        "  return k;",
        "}",
        "",
        "/* the reference at time t: q'' linear between knots, q' and q its integrals from the knot before */",
        "static void reference(int knots, double t, real *q, real *qd, real *qdd, real *fc) {",
        "  int k = 0, i;",
        "  double h, s, dq;",
        "  while (k < knots - 2 && t >= T[k + 1]) ++k;",
        "  h = T[k + 1] - T[k];",
        "  s = t - T[k];",
        "  if (s > h) s = h;",
        "  for (i = 0; i < N; ++i) {",
        "    dq = (REF[k + 1][2 * N + i] - REF[k][2 * N + i]) / h;",
        "    qdd[i] = (real)(REF[k][2 * N + i] + dq * s);",
        "    qd[i] = (real)(REF[k][N + i] + REF[k][2 * N + i] * s + dq * s * s / 2);",
        "    q[i] = (real)(REF[k][i] + REF[k][N + i] * s + REF[k][2 * N + i] * s * s / 2 + dq * s * s * s / 6);",
        "  }",
        "  *fc = (real)(FC[k] + (FC[k + 1] - FC[k]) * s / h);",
        "}",
        "",
        "/* the simulated arm: q'' with the cutting load -F_c n on the contact */",
        "static void arm(const real *q, const real *qd, const real *tau, const real *n, real fc, real *qdd) {",
        "  real g[M * N], load[N];",
        "  int i, j;",
        f"  {p}_contact_jacobian(q, g, work);",
        "  for (j = 0; j < N; ++j) {",
        "    load[j] = tau[j];",
        "    for (i = 0; i < M; ++i) load[j] -= g[i + j * M] * fc * n[i];",
        "  }",
        f"  {p}_forward_dynamics(q, qd, load, qdd, work);",
        "}",
        "",
        "int main(int argc, char **argv) {",
        f"  real n[M] = {{1{', 0' * (m - 1)}}}, q[N], qd[N], qr[N], qdr[N], qddr[N], a[N], tau[N], fc, norm = 0;",
        "  real x[M], xr[M];",
        "  double tol = 1e-3, rate = " + f"{RATE_HZ}" + ", dt, t, end, err_q = 0, err_x = 0;",
        "  int knots, i, steps, step;",
        "  if (argc < 2) {",
        '    fprintf(stderr, "usage: %s STROKE.csv [nx,ny[,nz] [tolerance_m [rate_hz]]]\\n", argv[0]);',
        "    return 2;",
        "  }",
        "  if (argc > 2) {",
        "    char *s = argv[2], *e;",
        "    for (i = 0; i < M; ++i) {",
        "      n[i] = (real)strtod(s, &e);",
        "      if (e == s) { fprintf(stderr, \"%s: direction: expected M numbers separated by commas, got %s\\n\", argv[0], argv[2]); return 2; }",
        "      s = *e == ',' ? e + 1 : e;",
        "    }",
        "  }",
        "  if (argc > 3) tol = strtod(argv[3], NULL);",
        "  if (argc > 4) rate = strtod(argv[4], NULL);",
        "  if (!(rate > 0) || !(tol > 0)) { fprintf(stderr, \"%s: expected a positive tolerance and rate\\n\", argv[0]); return 2; }",
        "  for (i = 0; i < M; ++i) norm += n[i] * n[i];",
        "  if (!(norm > 0)) { fprintf(stderr, \"%s: direction: expected a non-zero vector\\n\", argv[0]); return 2; }",
        f"  for (i = 0; i < M; ++i) n[i] /= {'sqrtf' if real == 'float' else 'sqrt'}(norm);",
        "  knots = read_stroke(argv[1]);",
        "  if (knots < 0) return 2;",
        "  dt = 1.0 / rate;",
        "  end = T[knots - 1];",
        "  reference(knots, T[0], q, qd, qddr, &fc);  /* the arm starts on the stroke's first knot */",
        "  steps = (int)ceil((end - T[0]) / dt);",
        "  for (step = 0; step < steps; ++step) {",
        "    real k1[2 * N], k2[2 * N], k3[2 * N], k4[2 * N], qs[N], qds[N];",
        "    t = T[0] + step * dt;",
        "    reference(knots, t + dt / 2, a, a, qddr, &fc);  /* the feed-forward q''_r at mid-step, the torque being held */",
        "    reference(knots, t, qr, qdr, a, &fc);",
        f"    for (i = 0; i < N; ++i) a[i] = qddr[i] + {KP}{f} * (qr[i] - q[i]) + {KD}{f} * (qdr[i] - qd[i]);",
        f"    {p}_cutting_dynamics(q, qd, a, n, fc, tau, work);  /* the controller: computed torque with the load */",
        "    /* the arm over one step, the torque held (classical Runge-Kutta) */",
        "    arm(q, qd, tau, n, fc, k1 + N);",
        "    for (i = 0; i < N; ++i) { k1[i] = qd[i]; qs[i] = q[i] + (real)(dt / 2) * k1[i]; qds[i] = qd[i] + (real)(dt / 2) * k1[N + i]; }",
        "    arm(qs, qds, tau, n, fc, k2 + N);",
        "    for (i = 0; i < N; ++i) { k2[i] = qds[i]; qs[i] = q[i] + (real)(dt / 2) * k2[i]; qds[i] = qd[i] + (real)(dt / 2) * k2[N + i]; }",
        "    arm(qs, qds, tau, n, fc, k3 + N);",
        "    for (i = 0; i < N; ++i) { k3[i] = qds[i]; qs[i] = q[i] + (real)dt * k3[i]; qds[i] = qd[i] + (real)dt * k3[N + i]; }",
        "    arm(qs, qds, tau, n, fc, k4 + N);",
        "    for (i = 0; i < N; ++i) {",
        "      k4[i] = qds[i];",
        "      q[i] += (real)(dt / 6) * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);",
        "      qd[i] += (real)(dt / 6) * (k1[N + i] + 2 * k2[N + i] + 2 * k3[N + i] + k4[N + i]);",
        "    }",
        "    reference(knots, t + dt, qr, qdr, qddr, &fc);",
        "    for (i = 0; i < N; ++i) if (fabs((double)(q[i] - qr[i])) > err_q) err_q = fabs((double)(q[i] - qr[i]));",
        f"    {p}_contact_position(q, x, work);",
        f"    {p}_contact_position(qr, xr, work);",
        "    {",
        "      double d = 0;",
        "      for (i = 0; i < M; ++i) d += (double)(x[i] - xr[i]) * (double)(x[i] - xr[i]);",
        "      if (sqrt(d) > err_x) err_x = sqrt(d);",
        "    }",
        "  }",
        '  printf("loop: %d steps at %g Hz over %g s (%d knots): largest joint error %.3g rad or m, contact error %.3g m (tolerance %g m)\\n",',
        "         steps, rate, end - T[0], knots, err_q, err_x, tol);",
        "  return err_x <= tol ? 0 : 1;",
        "}",
        "",
    ]
    return "\n".join(L)


def loop_makefile(plan: ExportPlan) -> str:
    """The Makefile lines that build ``loop`` (appended to the package's Makefile).

    Parameters
    ----------
    plan : ExportPlan
        The export plan.

    Returns
    -------
    str
        ``loop`` and its object, from the static library.
    """
    return "\n".join([
        "# the fixed-step loop example (export-c --loop): ./loop STROKE.csv",
        "loop.o: loop.c $(NAME).h",
        "\t$(CC) $(CPPFLAGS) $(CFLAGS) -c loop.c -o $@",
        "",
        "loop: loop.o lib$(NAME).a",
        "\t$(CC) $(CFLAGS) $(LDFLAGS) -o $@ loop.o lib$(NAME).a $(LDLIBS)",
        "",
    ])  # fmt: skip
