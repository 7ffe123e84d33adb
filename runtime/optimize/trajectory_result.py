"""What :class:`impulsekit.optimize.trajectory.TrajectoryOptimizer` returns: the stroke, its chips and its active limits."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from impulsekit.core.errors import InfeasibleError, OptimizationError, UnboundedImpulseError
from impulsekit.model import Model, workpiece, workpiece_inverse_mass
from impulsekit.optimize.messages import renamed_active

ACTIVE_REL = 1e-5
"""A limit within this fraction of itself (or of 1) at a knot is reported as active."""


def active_limits(model: Model, lim, sol: dict, hlo: float, hhi: float, dt_min: float) -> list[dict]:
    """The limits at their bounds: joint positions, velocities and torques per knot, the height, the time step.

    A closed chain's dependent joints' velocities (phi'_p = G_p q') are checked too.

    Parameters
    ----------
    model : Model
        The loaded model.
    lim : ActuatorLimits
        The limits.
    sol : dict
        The solution's parts (``joints`` (K, N), ``qd``, ``tau`` (K, n), ``height``).
    hlo : float
        The height's lower bound, m.
    hhi : float
        The height's upper bound, m.
    dt_min : float
        The smallest time step, s.

    Returns
    -------
    list of dict
        One per active limit: ``kind``, ``joint``, ``knot``, ``value``, ``limit`` and ``unit``.
    """
    out = []
    near = lambda val, b: math.isfinite(b) and abs(val - b) <= ACTIVE_REL * max(1.0, abs(b))  # noqa: E731
    ia = model.independent_index
    for k in range(sol["tau"].shape[0]):
        for i, name in enumerate(model.independent):
            t_unit, v_unit = ("N m", "rad/s") if model.joint_types[i] == "revolute" else ("N", "m/s")
            tau, qd = sol["tau"][k, i], sol["qd"][k, i]
            for kind, val, b, unit in (("torque", tau, lim.effort[i] if tau >= 0 else lim.effort_lower[i], t_unit),  # signed: asymmetric limits
                                       ("velocity", qd, math.copysign(lim.velocity[i], qd), v_unit)):
                if near(abs(val), abs(b)):
                    out.append({"kind": kind, "joint": name, "knot": k, "value": float(val), "limit": float(abs(b) if kind == "velocity" else b),
                                "unit": unit})
            lo, hi = model.joint_limits[ia[i]]
            q = sol["joints"][k, ia[i]]
            if near(q, lo) or near(q, hi):
                out.append({"kind": "position", "joint": name, "knot": k, "value": float(q), "limit": float(lo if near(q, lo) else hi), "unit": "rad"})
    dep = [i for i in range(model.n_joints) if i not in ia]
    if dep and lim.dependent_velocity.size:  # a closed chain's dependent joints: phi'_p = G_p q'
        kic = model.function("joint_kic")
        for k in range(sol["tau"].shape[0]):
            vd = np.asarray(kic(joints=sol["joints"][k])["joint_jacobian"])[dep] @ sol["qd"][k]
            for j, i in enumerate(dep):
                if near(abs(vd[j]), lim.dependent_velocity[j]):
                    out.append({"kind": "velocity", "joint": model.joints[i], "knot": k, "value": float(vd[j]), "limit": float(lim.dependent_velocity[j]),
                                "unit": "rad/s" if model.all_joint_types[i] == "revolute" else "m/s"})
    if hhi > hlo and (near(sol["height"], hlo) or near(sol["height"], hhi)):
        out.append({"kind": "height", "joint": None, "knot": None, "value": sol["height"], "limit": hlo if near(sol["height"], hlo) else hhi, "unit": "m"})
    return out


@dataclass
class TrajectoryResult:
    """An optimised stroke.

    Arrays per knot (K knots), per chip (one every d_saw, linear between knots).

    Parameters
    ----------
    model : str
        The model's name.
    joint_names : tuple of str
        Every joint.
    independent : tuple of str
        The independent joints.
    status : str
        "optimal", "infeasible", "unbounded" or "failed".
    success : bool
        Whether it is optimal.
    message : str
        What happened.
    objective : str
        "total", "min" or "power".
    value : float
        The objective: total F_imp over the chips (N s), the minimum per chip (N s) or the mean power (W).
    height : float
        The stroke's height, m.
    time : ndarray, shape (K,)
        Knot times, s.
    x : ndarray, shape (K,)
        Knot positions on the line, m.
    joints : ndarray, shape (K, N)
        Every joint, rad or m.
    qd : ndarray, shape (K, n)
        The independent joints' velocities, rad/s (or m/s).
    qdd : ndarray, shape (K, n)
        Their accelerations, rad/s^2 (or m/s^2).
    tau : ndarray, shape (K, n)
        Their torques, N m (or N).
    speed : ndarray, shape (K,)
        Contact speed along the line, m/s.
    impulse : ndarray, shape (K,)
        F_imp per chip at each knot, N s.
    chip_x : ndarray, shape (C,)
        The chips' positions, m.
    chip_impulse : ndarray, shape (C,)
        F_imp of each chip, N s (linear between knots).
    total_impulse : float
        Sum over the chips, N s.
    min_impulse : float
        The smallest per chip, N s.
    mean_power : float
        Mean power into the chips, W.
    limits : dict
        The limits (:meth:`ActuatorLimits.to_dict`).
    active_constraints : list of dict
        The limits at their bounds (:func:`active_limits`; ``active`` is its deprecated old name).
    constant_speed : dict or None
        The best constant-speed stroke's summary (the comparison).
    iterations : int
        IPOPT iterations.
    seconds : float
        Solve time, s.
    settings : dict, optional
        Knots, line (its ends, and its start point, unit axis and normal in the base frame),
        height bounds, d_saw, chips, workpiece, restitution, cutting force, rest, IPOPT status
        and violation.
    between_knots : dict or None
        The stroke checked densely along its own spline
        (:meth:`impulsekit.optimize.trajectory_check.BetweenKnots.to_dict`); None unless optimal.
    """

    model: str
    joint_names: tuple[str, ...]
    independent: tuple[str, ...]
    status: str
    success: bool
    message: str
    objective: str
    value: float
    height: float
    time: np.ndarray
    x: np.ndarray
    joints: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    speed: np.ndarray
    impulse: np.ndarray
    chip_x: np.ndarray
    chip_impulse: np.ndarray
    total_impulse: float
    min_impulse: float
    mean_power: float
    limits: dict
    active_constraints: list[dict]
    constant_speed: dict | None
    iterations: int
    seconds: float
    settings: dict = field(default_factory=dict)
    between_knots: dict | None = None

    @classmethod
    def build(cls, model: Model, status, stats, viol, objective, sol, xk, sk, line, F, V, n_chips, d_saw, lim, active, comparison,
              restitution, workpiece_mass, cutting_force, rest, seconds) -> TrajectoryResult:
        """The result from a solved (or failed) OCP.

        Parameters
        ----------
        model : Model
            The loaded model.
        status : str
            "optimal", "infeasible", "unbounded" or another failure.
        stats : dict
            IPOPT's statistics.
        viol : float
            The constraint violation.
        objective : str
            "total", "min" or "power".
        sol : dict
            The solution's parts (``dt``, ``height``, ``joints``, ``qd``, ``qdd``, ``tau``).
        xk : ndarray, shape (K,)
            Knot positions on the line, m.
        sk : ndarray, shape (K,)
            Knot distances from the stroke's start, m.
        line : dict
            The line's ends ``x0``, ``x1`` and height bounds ``lo``, ``hi``, m.
        F : ndarray, shape (K,)
            F_imp per chip at each knot, N s.
        V : ndarray, shape (K,)
            Contact speed at each knot, m/s.
        n_chips : int
            Chips along the stroke.
        d_saw : float
            Tooth pitch, m.
        lim : ActuatorLimits
            The limits.
        active : list of dict
            The limits at their bounds.
        comparison : dict or None
            The constant-speed comparison.
        restitution : float
            Coefficient of restitution e.
        workpiece_mass : float or str
            M_c, kg, or its name.
        cutting_force : float or "chips" or None
            The cutting-force model.
        rest : bool
            Start and end at rest.
        seconds : float
            Solve time, s.

        Returns
        -------
        TrajectoryResult
            The result; NaN arrays unless optimal.
        """
        ok = status == "optimal"
        K = xk.size
        chip_s = np.arange(n_chips) * d_saw
        chip_x = line["x0"] + np.sign(line["x1"] - line["x0"]) * chip_s
        t = np.r_[0.0, np.cumsum(sol["dt"])]
        chip_imp = np.interp(chip_s, sk, F) if ok else np.full(n_chips, np.nan)
        T = float(t[-1])
        power = float(np.sum((1 - restitution) * np.interp(chip_s, sk, F * V) / 2) / T) if ok else math.nan
        total, least = (float(np.sum(chip_imp)), float(np.min(chip_imp[1:-1] if rest else chip_imp))) if ok else (math.nan, math.nan)
        value = {"total": total, "min": least, "power": power}[objective]
        settings = {"knots": K, "line": [line["x0"], line["x1"]], "height_bounds": [line["lo"], line["hi"]], "d_saw": d_saw, "chips": n_chips,
                    "workpiece": workpiece(workpiece_mass), "restitution": restitution, "cutting_force": cutting_force, "rest": rest,
                    "line_start": np.asarray(line["origin"], dtype=float).tolist(), "line_axis": np.asarray(line["axis"], dtype=float).tolist(),
                    "line_normal": np.asarray(line["normal"], dtype=float).tolist(), "workpiece_inverse_mass": workpiece_inverse_mass(workpiece_mass),
                    "ipopt_status": stats["return_status"], "violation": viol}
        if ok:
            msg = (f"{objective}: {value:.6g} {'W' if objective == 'power' else 'N s'} at height {sol['height']:.4g} m; stroke {T:.4g} s, "
                   f"contact speed {np.min(V):.3g}..{np.max(V):.3g} m/s, {len(active)} active limits")
        elif status == "infeasible":
            msg = (f"no stroke of {model.name} from x = {line['x0']:g} to {line['x1']:g} m at a height in [{line['lo']:g}, {line['hi']:g}] m "
                   f"satisfies the joint limits (effort {lim.effort.tolist()}, velocity {lim.velocity.tolist()}): IPOPT {stats['return_status']} "
                   f"(it converged to a point of least violation, {viol:.3g}: locally infeasible, not a global proof)")
        elif status == "unbounded":
            msg = "the stroke reaches the smallest time step: the limits given do not bound the contact speed"
        else:
            msg = f"IPOPT did not converge ({stats['return_status']}, violation {viol:.3g})"
        arr = (lambda a: a) if ok else (lambda a: np.full(np.shape(a), np.nan))
        return cls(model.name, model.joints, model.independent, status, ok, msg, objective, value if ok else math.nan,
                   sol["height"] if ok else math.nan, arr(t), xk, arr(sol["joints"]), arr(sol["qd"]), arr(sol["qdd"]), arr(sol["tau"]),
                   arr(V), arr(F), chip_x, chip_imp, total, least, power, lim.to_dict(), active, comparison, int(stats.get("iter_count", 0)),
                   seconds, settings)

    @property
    def active(self) -> list:
        """Deprecated: the old name of :attr:`active_constraints` (DeprecationWarning)."""
        return renamed_active(self)

    def raise_for_status(self) -> TrajectoryResult:
        """The result itself if it succeeded, else a typed error.

        Returns
        -------
        TrajectoryResult
            ``self``.

        Raises
        ------
        InfeasibleError
            Status "infeasible": no stroke satisfies the limits.
        UnboundedImpulseError
            Status "unbounded": the limits do not bound the contact speed.
        OptimizationError
            Any other failure.
        """
        if self.status == "infeasible":
            raise InfeasibleError(self.message)
        if self.status == "unbounded":
            raise UnboundedImpulseError(self.message)
        if not self.success:
            raise OptimizationError(self.message)
        return self

    def to_dict(self) -> dict:
        """The result as a JSON-able dict.

        Returns
        -------
        dict
            Every field, arrays as lists, and ``duration`` (s, None unless successful).
        """
        lst = lambda a: np.asarray(a).tolist()  # noqa: E731
        return {"model": self.model, "status": self.status, "success": self.success, "message": self.message, "objective": self.objective,
                "value": self.value, "height": self.height, "total_impulse": self.total_impulse, "min_impulse": self.min_impulse,
                "mean_power": self.mean_power, "duration": float(self.time[-1]) if self.success else None, "joints": list(self.joint_names),
                "independent": list(self.independent), "time": lst(self.time), "x": lst(self.x), "joint_values": lst(self.joints), "qd": lst(self.qd),
                "qdd": lst(self.qdd), "tau": lst(self.tau), "speed": lst(self.speed), "impulse": lst(self.impulse),
                "chip_impulse": lst(self.chip_impulse), "limits": self.limits, "active_constraints": self.active_constraints, "constant_speed": self.constant_speed,
                "iterations": self.iterations, "seconds": self.seconds, "settings": self.settings,
                "between_knots": self.between_knots}

    def write_csv(self, path: str | Path) -> Path:
        """Write the stroke per knot, as a controller needs it.

        Per knot: time ``time_s``, position along the line ``s_m``, every joint ``q_<joint>``, the
        independent velocities ``qd_<joint>``, accelerations ``qdd_<joint>`` and torques ``tau_<joint>``
        (rad or m per joint type, /s, /s^2; N m or N), contact speed ``speed_m_s``, F_imp ``impulse_Ns``,
        and the cutting force ``cutting_force_N`` the torques include (N; 0 without one, F_imp v / d_saw
        for "chips"). Between knots q'' is linear in time (q a cubic), so a controller interpolates q''
        linearly and integrates q' and q from the knot before (the transcription's own spline).

        Parameters
        ----------
        path : str or pathlib.Path
            The CSV file to write.

        Returns
        -------
        pathlib.Path
            The file written.
        """
        path = Path(path)
        cf = self.settings.get("cutting_force")
        if cf is None:
            force = np.zeros(self.x.size)
        elif isinstance(cf, str):
            force = self.impulse * self.speed / self.settings["d_saw"]
        else:
            force = np.full(self.x.size, float(cf))
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            # the names every CSV shares (stroke, sweep, profile): s_m along the line, q_<joint>, units in the names
            w.writerow(["time_s", "s_m", *[f"q_{j}" for j in self.joint_names], *[f"qd_{j}" for j in self.independent],
                        *[f"qdd_{j}" for j in self.independent], *[f"tau_{j}" for j in self.independent], "speed_m_s", "impulse_Ns",
                        "cutting_force_N"])
            for k in range(self.x.size):
                w.writerow([repr(float(v)) for v in (self.time[k], self.x[k], *self.joints[k], *self.qd[k], *self.qdd[k], *self.tau[k],
                                                     self.speed[k], self.impulse[k], force[k])])
        return path
