"""What a joint-space or operational-space controller needs beyond the model's functions (``export-c --extra``).

Built at export from the model's own generated functions by casadi's differentiation (no formula of
the model is written here, and the model folder's files do not change):

- ``spatial_jacobian``: the contact frame's 6 x n Jacobian (3 x n planar) in the base frame's axes
  at the contact point, rows the contact point's velocity (``contact_jacobian``) then the contact
  link's angular velocity, ``omega^ = R' R^T`` from ``contact_orientation`` (Pinocchio's
  LOCAL_WORLD_ALIGNED frame Jacobian); and its drift ``J' q'``, the time derivative of the Jacobian
  times q' (the classical acceleration at q'' = 0), ``d(J q')/dq q'``;
- ``coriolis``: the Coriolis matrix ``C(q, q')`` of the Christoffel symbols of the inertia matrix,
  ``C_jk = sum_l 1/2 (dI*_jk/dq_l + dI*_jl/dq_k - dI*_kl/dq_j) q'_l``, so that ``C q'`` is the
  velocity term ``q'^T P* q'`` and ``I*' - 2 C`` is skew-symmetric (what passivity-based control uses).
  The symbols are the part of ``P*`` symmetric in its last two indices, which is how it is built
  when the model has ``inertia_power`` (differentiating I* gives the same, at 2.5 times the
  instructions for a 7-joint arm).

Serial models only: a closed chain's functions take every joint while its velocities are the
independent ones, which these derivatives would have to go through the closure for.
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca

from impulsekit.codegen.plan import EXTRA_NAMES as EXTRAS
from impulsekit.core.artifact import ModelArtifact
from impulsekit.core.errors import ExportError

DESCRIPTIONS = {
    "spatial_jacobian": "contact frame Jacobian [G^{v_I}; G^{w}] (base-frame axes at the contact point: the contact point's "
    "velocity, then the contact link's angular velocity) and its drift J' q' (the acceleration at q'' = 0)",
    "coriolis": "Coriolis matrix C(q, q') of the Christoffel symbols of I*: C q' = q'^T P* q', I*' - 2 C skew-symmetric",
}


def _needs(art: ModelArtifact, name: str, parts: tuple[str, ...]) -> None:
    missing = [p for p in parts if p not in art.functions]
    if missing:
        raise ExportError(f"--extra {name}: the model {art.name} has no {', '.join(missing)}")
    if art.closed:
        raise ExportError(f"--extra {name}: expected a serial model, got the closed chain {art.name} (not supported)")


def spatial_jacobian_function(art: ModelArtifact) -> ca.Function:
    """``spatial_jacobian(q, qd) -> (spatial_jacobian, spatial_drift)`` of a serial model.

    Parameters
    ----------
    art : ModelArtifact
        A serial model with ``contact_jacobian`` and ``contact_orientation``.

    Returns
    -------
    casadi.Function
        The Jacobian (6 x n; 3 x n planar: x, y, then the rotation about z) and its drift (6; 3 planar).

    Raises
    ------
    ExportError
        A closed chain, or a function is missing.
    """
    _needs(art, "spatial_jacobian", ("contact_jacobian", "contact_orientation"))
    n = len(art.independent)
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    jt = art.functions["contact_jacobian"](q)
    rot = art.functions["contact_orientation"](q)
    if art.planar:  # the absolute angle of the contact link
        jw = ca.jacobian(rot, q)
    else:
        cols = []
        for i in range(n):
            w = ca.jacobian(rot, q[i]).reshape((3, 3)) @ rot.T  # dR/dq_i R^T = [G^w_i]x
            cols.append(ca.vertcat(w[2, 1], w[0, 2], w[1, 0]))
        jw = ca.horzcat(*cols)
    jac = ca.densify(ca.vertcat(jt, jw))
    drift = ca.densify(ca.jtimes(jac @ qd, q, qd))
    return ca.Function("spatial_jacobian", [q, qd], [jac, drift], ["q", "qd"], ["spatial_jacobian", "spatial_drift"], {"cse": True})


def coriolis_function(art: ModelArtifact) -> ca.Function:
    """``coriolis(q, qd) -> coriolis``: the Christoffel Coriolis matrix of a serial model's I*.

    Parameters
    ----------
    art : ModelArtifact
        A serial model with ``inertia`` (and ``inertia_power``, used when present).

    Returns
    -------
    casadi.Function
        C(q, q'), n x n.

    Raises
    ------
    ExportError
        A closed chain, or the inertia is missing.
    """
    _needs(art, "coriolis", ("inertia",))
    n = len(art.independent)
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    c = ca.SX.zeros(n, n)
    if "inertia_power" in art.functions:
        # the Christoffel symbols are the part of P* symmetric in its last two indices (both give the velocity
        # term q'^T P* q', and a quadratic form has one symmetric representation): C_jk = sum_l sym(P*)_jkl q'_l
        p = art.functions["inertia_power"](q)  # entry (j, k n + l) = P*_jkl
        for j in range(n):
            for k in range(n):
                c[j, k] = sum(0.5 * (p[j, k * n + l] + p[j, l * n + k]) * qd[l] for l in range(n))
    else:  # P* left out (above 30 joints): differentiate I*
        inertia = art.functions["inertia"](q)
        d = [ca.jacobian(inertia.reshape((n * n, 1)), q[i]).reshape((n, n)) for i in range(n)]  # d[l][j, k] = dI*_jk/dq_l
        for j in range(n):
            for k in range(n):
                c[j, k] = sum(0.5 * (d[l][j, k] + d[k][j, l] - d[j][k, l]) * qd[l] for l in range(n))
    return ca.Function("coriolis", [q, qd], [ca.densify(c)], ["q", "qd"], ["coriolis"], {"cse": True})


BUILDERS = {"spatial_jacobian": spatial_jacobian_function, "coriolis": coriolis_function}


def with_extras(art: ModelArtifact, names) -> ModelArtifact:
    """``art`` with the ``--extra`` functions ``names`` added (descriptions and units with them).

    Parameters
    ----------
    art : ModelArtifact
        The model.
    names : iterable of str
        Names from :data:`EXTRAS`.

    Returns
    -------
    ModelArtifact
        A copy with the functions added.

    Raises
    ------
    ExportError
        An unknown name, a name the model already has, a closed chain or a missing part.
    """
    functions, descriptions, units = dict(art.functions), dict(art.descriptions), dict(art.units)
    q_units = art.units.get("inertia", {}).get("q", "rad")
    qd_units = art.units.get("contact_velocity", {}).get("qd", "rad/s")
    for name in dict.fromkeys(names):
        if name not in BUILDERS:
            raise ExportError(f"--extra: expected one of {', '.join(EXTRAS)}, got {name!r}")
        if name in art.functions:
            raise ExportError(f"--extra {name}: the model {art.name} already has a function of that name")
        functions[name] = BUILDERS[name](art)
        descriptions[name] = DESCRIPTIONS[name]
        outs = {"spatial_jacobian": {"spatial_jacobian": "m/rad | 1 (translation rows), 1 | 0 (rotation rows)",
                                     "spatial_drift": "m/s^2 (translation), rad/s^2 (rotation)"},
                "coriolis": {"coriolis": "kg m^2/s | kg m/s | kg/s"}}[name]  # fmt: skip
        units[name] = {"q": q_units, "qd": qd_units, **outs}
    return replace(art, functions=functions, descriptions=descriptions, units=units)
