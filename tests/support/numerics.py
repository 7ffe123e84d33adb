"""Independent numerical references the tests compare the generated functions against.

Nothing here goes through impulsekit: finite-difference stencils, Christoffel symbols from a
mass matrix's derivative, the impact as one Lagrange-multiplier linear solve, and a tolerance
check whose message says what differed.
"""

from __future__ import annotations

import numpy as np


def assert_close(got, want, rtol: float, what: str, atol: float = 0.0) -> None:
    """max |got - want| <= rtol * max |want| + atol, with a message that says what differed."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    assert got.shape == want.shape, f"{what}: shape {got.shape}, expected {want.shape}"
    err = float(np.max(np.abs(got - want))) if got.size else 0.0
    scale = float(np.max(np.abs(want))) if want.size else 0.0
    assert err <= rtol * scale + atol, (
        f"{what}: max abs error {err:.3e} exceeds {rtol:.0e} x {scale:.3e} (+{atol:.0e})\ngot\n{got}\nexpected\n{want}"
    )


def stencil(f, x0, direction, h):
    """4th-order central difference of f along direction at x0: d/dt f(x0 + t direction) at t = 0."""
    d = np.asarray(direction, dtype=float)
    return (-f(x0 + 2 * h * d) + 8 * f(x0 + h * d) - 8 * f(x0 - h * d) + f(x0 - 2 * h * d)) / (12 * h)


def christoffel(dm: np.ndarray) -> np.ndarray:
    """Gamma_jkl = 1/2 (dM_jk/dq_l + dM_jl/dq_k - dM_kl/dq_j) from dm[j, k, l] = dM_jk / dq_l."""
    return 0.5 * (dm + np.transpose(dm, (0, 2, 1)) - np.transpose(dm, (2, 0, 1)))


def impact_solve(M, A, J, n, speed, e, mc) -> tuple[np.ndarray, np.ndarray, float]:
    """(dphi', Lambda, f): the Lagrange-multiplier solve of the impact, with the chip as a body."""
    N, k = M.shape[0], A.shape[0]
    K = np.zeros((N + k + 1, N + k + 1))
    K[:N, :N], K[:N, N:N + k], K[:N, -1] = M, -A.T, -(J.T @ n)
    K[N:N + k, :N] = A
    K[-1, :N], K[-1, -1] = n @ J, 1.0 / mc
    rhs = np.zeros(N + k + 1)
    rhs[-1] = -(1 + e) * speed
    sol = np.linalg.solve(K, rhs)
    return sol[:N], sol[N:N + k], float(sol[-1])
