"""Sensitivities of the impulse to a parametric model's parameters: dF/dp with the posture fixed and with it re-optimised.

* **Posture fixed** (:func:`impulse_sensitivity`): the casadi derivative of F_imp (eq. 19) with
  respect to ``p`` at a given posture. For a closed chain the independent joints stay fixed and
  the dependent ones follow the closure h(phi, p) = 0: ``dphi_d/dp = -A_d^-1 dh/dp``.
* **Posture re-optimised** (:func:`optimal_impulse_sensitivity`): F*(p) = max over the postures
  that put the contact at a task point. By the envelope theorem,
  ``dmob*/dp = d/dp [mob + lam^T g](q*, p)`` with the multipliers lam of the posture NLP at its
  optimum (:class:`~impulsekit.design.posture.PointPosture`); no derivative of q* is needed.
  ``F = (1+e) |v| / (mob + 1/M_c)`` turns it into dF*/dp.

Both are exact derivatives (casadi's algorithmic differentiation of the generated functions),
not differences; the tests check them against central differences of re-evaluated models and
re-solved NLPs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from impulsekit.design.posture import Impact, PointPosture, call, impulse_sx
from impulsekit.design.quantities import require_parameters
from impulsekit.model import Model
from impulsekit.model import load as load_model


@dataclass(frozen=True)
class Sensitivity:
    """dF/dp of one impulse, by parameter.

    Parameters
    ----------
    names : tuple of str
        The base parameters, in the order of ``p``.
    params : ndarray
        Their values.
    units : tuple of str
        Their units.
    impulse : float
        F_imp at ``params``, N s.
    gradient : ndarray
        dF/dp, N s per unit of each parameter.
    posture : ndarray
        Every joint at which it was taken, rad or m.
    mode : {"posture fixed", "posture re-optimised"}
        Whether the posture moved with ``p``.
    fixed_gradient : ndarray, optional
        Re-optimised only: dF/dp with the posture held at the optimum (the difference is what
        re-optimising the posture buys).
    multipliers : ndarray, optional
        Re-optimised only: the posture NLP's multipliers (task point rows, then closure rows).
    """

    names: tuple[str, ...]
    params: np.ndarray
    units: tuple[str, ...]
    impulse: float
    gradient: np.ndarray
    posture: np.ndarray
    mode: str
    fixed_gradient: np.ndarray | None = None
    multipliers: np.ndarray | None = field(default=None, repr=False)

    @property
    def relative(self) -> np.ndarray:
        """(p / F) dF/dp: the relative change of F per relative change of each parameter (dimensionless)."""
        return self.gradient * self.params / self.impulse

    def to_dict(self, joints: tuple[str, ...]) -> dict:
        """The sensitivity as JSON-ready values (units in the key names).

        Parameters
        ----------
        joints : tuple of str
            Every joint's name (the posture is given by name).

        Returns
        -------
        dict
            The sensitivity.
        """
        rows = []
        for k, name in enumerate(self.names):
            row = {"name": name, "value": float(self.params[k]), "unit": self.units[k], "dF_dp_Ns_per_unit": float(self.gradient[k]),
                   "relative": float(self.relative[k])}
            if self.fixed_gradient is not None:
                row["dF_dp_posture_fixed_Ns_per_unit"] = float(self.fixed_gradient[k])
            rows.append(row)
        return {"mode": self.mode, "impulse_Ns": self.impulse, "joints": dict(zip(joints, (float(v) for v in self.posture))), "parameters": rows}


def _at(model: Model, params: dict | None) -> Model:
    require_parameters(model)
    if not params:
        return model
    values = model.parameters.values(params, model.name)
    return model if np.array_equal(values, model.params) else load_model(model.path, params=dict(zip(model.parameters.names, values)))


def _gradient_fixed(model: Model, joints: np.ndarray, p: np.ndarray, task: Impact) -> tuple[float, np.ndarray]:
    """F and its total derivative in p with the independent joints held (the dependent ones on the closure)."""
    ps, qs = ca.SX.sym("p", len(p)), ca.SX.sym("q", model.n_joints)
    imp, _ = impulse_sx(model, qs, ps, task)
    outs = [imp, ca.jacobian(imp, ps), ca.jacobian(imp, qs)]
    if model.closed:
        h = call(model, "closure", qs, ps)["residual"]
        outs += [ca.jacobian(h, ps), ca.jacobian(h, qs)]
    vals = [np.asarray(v, float) for v in ca.Function("fixed", [qs, ps], outs)(joints, p)]
    F, dFdp = vals[0].item(), vals[1].ravel()
    if model.closed:
        dep = [i for i in range(model.n_joints) if i not in model.independent_index]
        dFdq, dhdp, A = vals[2].ravel(), vals[3], vals[4]
        dphi = -np.linalg.solve(A[:, dep], dhdp) if A.shape[0] == len(dep) else -np.linalg.lstsq(A[:, dep], dhdp, rcond=None)[0]
        dFdp = dFdp + dFdq[dep] @ dphi
    return F, dFdp


def impulse_sensitivity(model: Model, q, direction="x", speed: float = 0.6, workpiece_mass="soft", restitution: float = 0.0,
                        params: dict | None = None, guess=None) -> Sensitivity:
    """dF_imp/dp at a posture held fixed.

    Parameters
    ----------
    model : Model
        A parametric model (:func:`impulsekit.load` of a spec with ``[parameters]``).
    q : array_like, shape (n,)
        The independent joints, rad or m (a closed chain's dependent joints are assembled).
    direction : array_like or str, optional
        The contact normal n (``"x"``, ``"-y"``, or components; default +x).
    speed : float, optional
        Contact speed, m/s (default 0.6).
    workpiece_mass : float or str, optional
        M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"`` (default soft).
    restitution : float, optional
        Coefficient of restitution e in [0, 1] (default 0).
    params : dict of str to float, optional
        Parameter values (default: the model's).
    guess : array_like, optional
        A closed chain's assembly guess (every joint).

    Returns
    -------
    Sensitivity
        ``mode`` "posture fixed".

    Raises
    ------
    ModelNotParametricError
        The model has no parameters.

    Examples
    --------
    A two-link planar arm whose upper-arm length is a parameter, derived (sympy, once) and loaded:

    >>> import tempfile, tomllib
    >>> from pathlib import Path
    >>> import impulsekit as ik
    >>> from impulsekit.modeling.derive import derive
    >>> from impulsekit.modeling.spec import parse_spec
    >>> spec = parse_spec(tomllib.loads('''
    ... name = "two_link"
    ... planar = true
    ... gravity = [0, -9.81, 0]
    ... parameters = { upper = { value = 0.33, bounds = [0.2, 0.45], unit = "m" } }
    ... [[chain]]
    ... name = "arm"
    ... [[chain.link]]
    ... name = "upper_arm"
    ... joint = { name = "shoulder", type = "revolute", axis = [0, 0, 1], limits = [-3.1416, 3.1416], effort = 68.6 }
    ... mass = "2.1 * upper / 0.33"
    ... com = ["upper / 2", 0, 0]
    ... inertia = [0.02]
    ... [[chain.link]]
    ... name = "forearm"
    ... joint = { name = "elbow", type = "revolute", axis = [0, 0, 1], xyz = ["upper", 0, 0], limits = [0.0, 2.79], effort = 70.0 }
    ... mass = 1.3
    ... com = [0.13, 0, 0]
    ... inertia = [0.008]
    ... [contact]
    ... chain = "arm"
    ... link = "forearm"
    ... xyz = [0.26, 0, 0]
    ... '''))
    >>> tmp = tempfile.TemporaryDirectory()
    >>> m = ik.load(derive(spec, Path(tmp.name) / "two_link"))
    >>> from impulsekit.design import impulse_sensitivity
    >>> s = impulse_sensitivity(m, [0.3, 1.2])
    >>> s.names, s.mode
    (('upper',), 'posture fixed')
    >>> f = [ik.load(m.path, params={"upper": 0.33 + h}).impulse([0.3, 1.2], (1, 0)) for h in (1e-5, -1e-5)]
    >>> bool(abs(s.gradient[0] - (f[0] - f[1]) / 2e-5) < 1e-6)  # against a central difference
    True
    >>> tmp.cleanup()
    """
    m = _at(model, params)
    task = Impact.of(m, direction, speed, workpiece_mass, restitution)
    joints, _ = m._q(q, guess=guess)
    joints = np.asarray(joints, float).reshape(-1)
    F, grad = _gradient_fixed(m, joints, m.params, task)
    t = m.parameters
    return Sensitivity(t.names, m.params.copy(), t.units, F, grad, joints, "posture fixed")


def optimal_impulse_sensitivity(model: Model, point, direction="x", speed: float = 0.6, workpiece_mass="soft", restitution: float = 0.0,
                                params: dict | None = None, starts: int = 16, start=None) -> Sensitivity:
    """dF*/dp of the impulse-optimal posture at a task point (the posture re-optimised, envelope theorem).

    The optimum is the existing optimiser's (:func:`impulsekit.optimize.optimize` with the contact
    pinned at ``point``, joint limits only), polished by :class:`~impulsekit.design.posture.PointPosture`.

    Parameters
    ----------
    model : Model
        A parametric model.
    point : array_like, shape (m,)
        The task point, base frame, m.
    direction : array_like or str, optional
        The contact normal n (``"x"``, ``"-y"``, or components; default +x).
    speed : float, optional
        Contact speed, m/s (default 0.6).
    workpiece_mass : float or str, optional
        M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"`` (default soft).
    restitution : float, optional
        Coefficient of restitution e in [0, 1] (default 0).
    params : dict of str to float, optional
        Parameter values (default: the model's).
    starts : int, optional
        The optimiser's multi-start seeds.
    start : array_like, optional
        Every joint: polish from this posture instead of running the optimiser.

    Returns
    -------
    Sensitivity
        ``mode`` "posture re-optimised", with ``fixed_gradient`` and ``multipliers``.

    Raises
    ------
    OptimizationError
        The optimiser found no posture reaching ``point``, or the polish did not converge.

    Examples
    --------
    A two-link planar arm whose upper-arm length is a parameter, derived (sympy, once) and loaded:

    >>> import tempfile, tomllib
    >>> from pathlib import Path
    >>> import impulsekit as ik
    >>> from impulsekit.modeling.derive import derive
    >>> from impulsekit.modeling.spec import parse_spec
    >>> spec = parse_spec(tomllib.loads('''
    ... name = "two_link"
    ... planar = true
    ... gravity = [0, -9.81, 0]
    ... parameters = { upper = { value = 0.33, bounds = [0.2, 0.45], unit = "m" } }
    ... [[chain]]
    ... name = "arm"
    ... [[chain.link]]
    ... name = "upper_arm"
    ... joint = { name = "shoulder", type = "revolute", axis = [0, 0, 1], limits = [-3.1416, 3.1416], effort = 68.6 }
    ... mass = "2.1 * upper / 0.33"
    ... com = ["upper / 2", 0, 0]
    ... inertia = [0.02]
    ... [[chain.link]]
    ... name = "forearm"
    ... joint = { name = "elbow", type = "revolute", axis = [0, 0, 1], xyz = ["upper", 0, 0], limits = [0.0, 2.79], effort = 70.0 }
    ... mass = 1.3
    ... com = [0.13, 0, 0]
    ... inertia = [0.008]
    ... [contact]
    ... chain = "arm"
    ... link = "forearm"
    ... xyz = [0.26, 0, 0]
    ... '''))
    >>> tmp = tempfile.TemporaryDirectory()
    >>> m = ik.load(derive(spec, Path(tmp.name) / "two_link"))
    >>> from impulsekit.design import optimal_impulse_sensitivity
    >>> s = optimal_impulse_sensitivity(m, [0.4, -0.2], starts=4)
    >>> s.mode, round(s.impulse, 4)
    ('posture re-optimised', 0.1674)
    >>> round(float(s.gradient[0]), 3), round(float(s.fixed_gradient[0]), 3)  # N s per m: re-optimised, posture held
    (-0.195, 0.005)
    >>> tmp.cleanup()
    """
    m = _at(model, params)
    task = Impact.of(m, direction, speed, workpiece_mass, restitution)
    target = np.asarray(point, dtype=float).reshape(-1)
    if start is None:
        from impulsekit.optimize import optimize
        from impulsekit.optimize.regions import Point

        res = optimize(m, region=Point(tuple(target)), direction=task.direction, speed=task.speed, restitution=task.restitution,
                       workpiece_mass=(1.0 / task.inverse_mass) if task.inverse_mass > 0 else "wall", starts=starts)
        res.raise_for_status()
        q = np.asarray(res.q, float)
        start = q if len(q) == m.n_joints else np.asarray(m.assemble(q).joints, float).reshape(-1)
    sol = PointPosture(m, task).solve(m.params, target, np.asarray(start, float))
    scale = -(1.0 + task.restitution) * task.speed / (sol["mobility"] + task.inverse_mass) ** 2  # dF/dmob
    _, fixed = _gradient_fixed(m, sol["q"], m.params, task) if not m.closed else (None, _fixed_all(m, sol["q"], task))
    t = m.parameters
    return Sensitivity(t.names, m.params.copy(), t.units, sol["impulse"], scale * sol["envelope"], sol["q"], "posture re-optimised",
                       fixed_gradient=fixed, multipliers=sol["lam_g"])


def _fixed_all(m: Model, joints: np.ndarray, task: Impact) -> np.ndarray:
    """A closed chain's dF/dp with its independent joints held at the optimum's."""
    return _gradient_fixed(m, joints, m.params, task)[1]
