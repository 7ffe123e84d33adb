"""The closure h(phi) and its Jacobian A in mpmath, for the reference posture's last digits.

derive writes a closed chain's assembled reference posture into the manifest and the C
example. Computed in float64, its last digits would follow the CPU (OpenBLAS kernels, libm
variants); solved here from the sympy closure at :data:`DIGITS` significant digits, then
rounded (:mod:`impulsekit.modeling.sx.closure`), they do not. Only the definitions of
the ladder that the closure needs are evaluated, in the ladder's order.
"""

from __future__ import annotations

from collections.abc import Callable

import mpmath
import sympy as sp

from impulsekit.modeling.symbolic.ladder import needed_definitions
from impulsekit.modeling.symbolic.parameters import defaults

DIGITS = 30  # working precision of the polish, significant decimal digits


def closure_mpmath(arm) -> Callable[[list], tuple[mpmath.matrix, mpmath.matrix]]:
    """``f(phi) -> (h, A)`` in mpmath for a closed chain's symbolic model.

    Parameters
    ----------
    arm : SymbolicArm
        The symbolic model (its joints ``q``, ladder and closure rows).

    Returns
    -------
    callable
        ``f(phi)`` with phi N numbers (floats or mpf), returning h (rows x 1) and A (rows x N)
        as mpmath matrices at the current mpmath precision (call it under
        ``mpmath.workdps(DIGITS)``).
    """
    h = list(arm.closure_residual())
    A = arm.closure_jacobian()
    rows, n = A.shape
    flat = h + [A[i, j] for i in range(rows) for j in range(n)]
    roots = set().union(*(sp.sympify(e).free_symbols for e in flat)) if flat else set()
    needed = needed_definitions(arm.ladder.defs, roots)
    defs = [(s, e) for s, e in arm.ladder.defs.items() if s in needed]  # ladder order: each in earlier ones only
    p = defaults(arm.spec)  # a parametric model's closure at the parameters' defaults
    fn = sp.lambdify([list(arm.q), list(p)], flat, modules="mpmath", cse=lambda exprs: (defs, exprs))

    def evaluate(phi):
        vals = fn([mpmath.mpf(v) for v in phi], [mpmath.mpf(v) for v in p.values()])
        return mpmath.matrix(vals[:rows]), mpmath.matrix([vals[rows + i * n: rows + (i + 1) * n] for i in range(rows)])

    return evaluate
