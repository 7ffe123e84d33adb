"""Each part of the symbolic model checked on its own, against sympy differentiation of the part below it.

* kinematics: the contact KIC G^{v_I} is d x / d phi, and H^{v_I} is d G / d phi
  (:class:`~impulsekit.modeling.symbolic.kinematics.ArmKinematics` alone, no dynamics);
* dynamics: the gravity load is d V / d phi for V = -sum_i m_i g . c_i, and I* is symmetric
  (:func:`~impulsekit.modeling.symbolic.dynamics.body_sums` over those kinematics);
* constraints: the closure Jacobian is d h / d phi and its second-order KIC d A / d phi
  (:func:`~impulsekit.modeling.symbolic.constraints.closure_constraints`).

Differentiation here is sympy's, of explicit expressions: an independent route to the
geometric construction the model uses. Values are compared at seeded random postures.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from impulsekit.modeling.spec import load_spec
from impulsekit.modeling.symbolic.constraints import closure_constraints
from impulsekit.modeling.symbolic.dynamics import body_sums
from impulsekit.modeling.symbolic.kinematics import ArmKinematics, num
from tests.support import randomarms as ra

SPECS = Path(__file__).resolve().parents[2] / "modeling" / "specs"


def _value(expr, subs) -> np.ndarray:
    return np.array(sp.Matrix(expr).xreplace(subs).evalf(20).tolist(), dtype=float)


def _postures(n: int, seed: int, count: int = 2) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.uniform(-1.5, 1.5, n) for _ in range(count)]


def _arms():
    spatial = ra.spatial_arm(seed=302, n=3, prismatic=1, fixed=True, massless=False, tool=True)
    return {
        "human_arm": load_spec(SPECS / "human_arm.toml"),
        "planar_prismatic": load_spec(ra.planar_arm(seed=311, n=3, prismatic=1, fixed=True).toml_path()),
        "spatial": load_spec(spatial.urdf_path(), **spatial.derive_kwargs()),
    }


ARMS = _arms()


@pytest.mark.parametrize("case", sorted(ARMS))
def test_kinematics_alone_contact_kics_are_derivatives(case):
    kin = ArmKinematics(ARMS[case])
    L, q, n = kin.ladder, kin.q, kin.n
    x = L.explicit(kin.contact_position())
    G = L.explicit(kin.contact_jacobian())
    H = L.explicit(kin.contact_hessian())
    dx = x.jacobian(q)
    dG = sp.Matrix([[sp.diff(G[r, k], q[l]) for k in range(n) for l in range(n)] for r in range(G.rows)])
    for qv in _postures(n, 11):
        subs = {s: sp.Float(v, 20) for s, v in zip(q, qv)}
        np.testing.assert_allclose(_value(G, subs), _value(dx, subs), rtol=0, atol=1e-12, err_msg=f"{case}: G != dx/dq")
        np.testing.assert_allclose(_value(H, subs), _value(dG, subs), rtol=0, atol=1e-12, err_msg=f"{case}: H != dG/dq")


@pytest.mark.parametrize("case", sorted(ARMS))
def test_body_sums_gravity_is_the_potential_gradient(case):
    kin = ArmKinematics(ARMS[case])
    sums = body_sums(kin)
    L, q, n = kin.ladder, kin.q, kin.n
    g = [num(v) for v in kin.spec.gravity]
    potential = sp.Add(*[-num(b.mass) * sum(gi * ci for gi, ci in zip(g, b.com)) for b in kin.bodies if b.mass > 0])
    dV = sp.Matrix([L.explicit(potential)]).jacobian(q).T
    grav = L.explicit(sp.Matrix(sums.gravity))
    inertia = L.explicit(sp.Matrix(sums.inertia))
    assert set(sums.body_kics) == {i for i, b in enumerate(kin.bodies) if b.mass > 0}
    for qv in _postures(n, 12):
        subs = {s: sp.Float(v, 20) for s, v in zip(q, qv)}
        np.testing.assert_allclose(_value(grav, subs), _value(dV, subs), rtol=0, atol=1e-12, err_msg=f"{case}: gravity != dV/dq")
        i_val = _value(inertia, subs)
        np.testing.assert_array_equal(i_val, i_val.T)
        assert np.linalg.eigvalsh(i_val).min() > 0, f"{case}: I* not positive definite at {qv}"


@pytest.mark.parametrize("name", ["five_bar", "dual_arm"])
def test_closure_rows_are_derivatives(name):
    """Point rows and planar weld rows: A = dh/dq everywhere (atan2(sin d, cos d) has derivative dd), hessian = dA/dq."""
    kin = ArmKinematics(load_spec(SPECS / f"{name}.toml"))
    rows = closure_constraints(kin)
    L, q, n = kin.ladder, kin.q, kin.n
    assert len(rows.rows) == len(rows.jacobian) == len(rows.hessian) == len(rows.labels) > 0
    h = L.explicit(sp.Matrix(rows.rows))
    A = L.explicit(sp.Matrix(rows.jacobian))
    Hh = L.explicit(sp.Matrix([[hk[k][l] for k in range(n) for l in range(n)] for hk in rows.hessian]))
    dh = h.jacobian(q)
    dA = sp.Matrix([[sp.diff(A[i, k], q[l]) for k in range(n) for l in range(n)] for i in range(A.rows)])
    for qv in _postures(n, 13):
        subs = {s: sp.Float(v, 20) for s, v in zip(q, qv)}
        np.testing.assert_allclose(_value(A, subs), _value(dh, subs), rtol=0, atol=1e-12, err_msg=f"{name}: A != dh/dq")
        np.testing.assert_allclose(_value(Hh, subs), _value(dA, subs), rtol=0, atol=1e-12, err_msg=f"{name}: hessian != dA/dq")
