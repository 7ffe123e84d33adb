"""A loaded model: the generated casadi functions behind a numpy API (no sympy here).

Every method takes one posture ``q`` of shape ``(n,)`` or a batch of shape ``(N, n)``. A
batch is evaluated in bulk by casadi's ``map`` (fixed-size chunks, mapped functions cached),
never by a Python loop over postures.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from runtime.errors import ArtifactError, InputError
from runtime.manifest import read_manifest, tool_versions

log = logging.getLogger(__name__)

MATERIALS = {"soft": 0.35, "hard": 0.7}
"""Workpiece effective masses of the paper (kg): plastic and steel (section 5)."""

SINGULAR_RATIO = 1e10
"""A posture is singular along n when the arm's effective mass along n exceeds this many
times the arm's total mass: the arm cannot move along n (a kinematic singularity)."""

CHUNK = 8192
"""Postures per mapped casadi call in batch evaluation."""


def bundled_dir() -> Path:
    return Path(str(resources.files("generated")))


def bundled_models() -> list[str]:
    root = bundled_dir()
    return sorted(p.name for p in root.iterdir() if (p / "manifest.json").is_file())


def resolve(name_or_path: str | os.PathLike) -> Path:
    """A model directory from a path, ``./generated/<name>``, or the bundled models."""
    p = Path(name_or_path)
    if (p / "manifest.json").is_file():
        return p
    s = str(name_or_path)
    if "/" not in s and os.sep not in s:
        for cand in (Path("generated") / s, bundled_dir() / s):
            if (cand / "manifest.json").is_file():
                return cand
    if p.exists():
        raise ArtifactError(f"{p}: no manifest.json; not a generated model directory (run impulsekit derive SPEC)")
    known = ", ".join(bundled_models()) or "none"
    raise ArtifactError(f"unknown model {s!r}: not a directory and not a bundled model (bundled: {known})")


def load(name_or_path: str | os.PathLike) -> Model:
    """Load a generated model, verifying its manifest against its files.

    Parameters
    ----------
    name_or_path
        A bundled model name (``"human_arm"``, ``"testbed"``) or a ``generated/<model>/`` path.
    """
    return Model(resolve(name_or_path))


def workpiece_inverse_mass(mass: float | str) -> float:
    """1 / M_c for a mass in kg, ``"soft"``/``"hard"``, or ``inf``/``"wall"`` (a rigid wall: 0)."""
    if isinstance(mass, str):
        key = mass.strip().lower()
        if key in MATERIALS:
            return 1.0 / MATERIALS[key]
        if key in ("wall", "inf", "infinity", "rigid"):
            return 0.0
        try:
            mass = float(key)
        except ValueError:
            raise InputError(f"workpiece mass: expected a mass in kg, soft, hard or wall, got {mass!r}") from None
    mass = float(mass)
    if math.isnan(mass) or mass <= 0:
        raise InputError(f"workpiece mass: expected a positive mass in kg (inf for a rigid wall), got {mass}")
    return 0.0 if math.isinf(mass) else 1.0 / mass


@dataclass(frozen=True)
class ImpulseReport:
    """The impulse model at one posture or a batch (arrays with a leading N axis).

    Attributes
    ----------
    impulse : F_imp, eq. (19), N s, non-negative (inf when ``singular`` against a rigid wall)
    impulse_vector : F~_I, eq. (12), the impulse on the arm at the contact, (m,), N s
    velocity_jump : joint velocity jump, eq. (6), (n,)
    effective_mass : the arm's effective mass along n, kg (inf when singular)
    mobility : n^T G I*^-1 G^T n, 1/kg
    singular : the arm cannot move along n at this posture (see ``SINGULAR_RATIO``)
    """

    impulse: np.ndarray | float
    impulse_vector: np.ndarray
    velocity_jump: np.ndarray
    effective_mass: np.ndarray | float
    mobility: np.ndarray | float
    singular: np.ndarray | bool


class Model:
    """A generated model loaded for evaluation (see :func:`load`)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.manifest = read_manifest(self.path)
        mf = self.manifest
        self.name: str = mf["model"]
        self.joints: tuple[str, ...] = tuple(mf["joints"])
        self.independent: tuple[str, ...] = tuple(mf.get("independent", mf["joints"]))
        self.joint_types: tuple[str, ...] = tuple(mf["joint_types"])
        self.n = len(self.joints)
        self.task_dim: int = int(mf["task_dim"])
        self.planar: bool = bool(mf["planar"])
        self.limits = np.array([[float(lo), float(hi)] for lo, hi in mf["limits"]], dtype=float).reshape(self.n, 2)
        self.spec: dict = mf.get("spec", {})
        self.total_mass = sum(lk["mass"] for ch in self.spec.get("chains", []) for lk in ch["links"]) or 1.0
        tools = tool_versions()
        if mf["tools"].get("casadi") != tools["casadi"]:
            log.warning("%s was generated with casadi %s, running %s", self.path, mf["tools"].get("casadi"), tools["casadi"])
        self._functions: dict[str, ca.Function] = {}
        self._maps: dict[tuple[str, int], ca.Function] = {}
        for fname, entry in mf["functions"].items():
            try:
                f = ca.Function.deserialize((self.path / entry["file"]).read_text())
            except RuntimeError as exc:
                raise ArtifactError(f"{self.path / entry['file']}: not a loadable casadi function ({str(exc).splitlines()[0]})") from None
            names = [f.name_in(i) for i in range(f.n_in())]
            if names != [i["name"] for i in entry["inputs"]]:
                raise ArtifactError(f"{self.path / entry['file']}: inputs: expected {[i['name'] for i in entry['inputs']]} from the manifest, got {names}")
            self._functions[fname] = f

    def __repr__(self) -> str:
        return f"<impulsekit model {self.name!r}: {self.n} joints, {'planar' if self.planar else 'spatial'}, {self.path}>"

    # ------------------------------------------------------------------ plumbing
    @property
    def function_names(self) -> list[str]:
        return sorted(self._functions)

    def function(self, name: str) -> ca.Function:
        """The casadi function ``name`` (symbolic use: NLPs, further code generation)."""
        try:
            return self._functions[name]
        except KeyError:
            raise ArtifactError(f"{self.path}: no function {name!r}; has {', '.join(self.function_names)}") from None

    def _q(self, q, name: str = "q") -> tuple[np.ndarray, bool]:
        a = np.asarray(q, dtype=float)
        batch = a.ndim == 2
        if a.ndim == 1:
            a = a[None, :]
        if a.ndim != 2 or a.shape[1] != self.n:
            raise InputError(f"{name}: expected {self.n} joint values ({', '.join(self.joints)}), got shape {np.shape(q)}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"{name}: expected finite joint values, got {a[~np.all(np.isfinite(a), axis=1)][0].tolist()}")
        return a, batch

    def _vec(self, v, n_rows: int, name: str, size: int | None = None) -> np.ndarray:
        size = self.task_dim if size is None else size
        a = np.asarray(v, dtype=float)
        if a.ndim == 1:
            a = a[None, :]
        if a.ndim != 2 or a.shape[1] != size or a.shape[0] not in (1, n_rows):
            raise InputError(f"{name}: expected {size} components (or one row per posture), got shape {np.shape(v)}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"{name}: expected finite values, got {np.asarray(v).tolist()}")
        return a

    def _direction(self, d, n_rows: int) -> np.ndarray:
        a = self._vec(d, n_rows, "direction")
        norms = np.linalg.norm(a, axis=1)
        if np.any(norms < 1e-12):
            raise InputError(f"direction: expected a non-zero vector, got {np.asarray(d).tolist()}")
        return a / norms[:, None]

    def evaluate(self, name: str, **inputs) -> dict[str, np.ndarray]:
        """Evaluate function ``name`` for one set of inputs or a batch.

        Each input is a vector (one case) or an (N, size) array (one row per case); one-row
        inputs are broadcast. Every output comes back as an (N, rows, cols) array, N >= 1.
        """
        f = self.function(name)
        rows = 1
        cols = {}
        for i in range(f.n_in()):
            nm = f.name_in(i)
            if nm not in inputs:
                raise InputError(f"{name}: missing input {nm!r}")
            a = np.atleast_2d(np.asarray(inputs[nm], dtype=float))
            cols[nm] = a
            rows = max(rows, a.shape[0])
        args = {}
        for nm, a in cols.items():
            if a.shape[0] not in (1, rows):
                raise InputError(f"{name}: input {nm!r} has {a.shape[0]} rows, expected 1 or {rows}")
            args[nm] = a.T  # casadi: one column per case
        if rows == 1:
            res = f(**{k: ca.DM(v) for k, v in args.items()})
            return {k: np.array(v.full())[None] for k, v in res.items()}
        return self._batch(name, f, args, rows)

    def _batch(self, name: str, f: ca.Function, args: dict[str, np.ndarray], rows: int) -> dict[str, np.ndarray]:
        chunk = min(CHUNK, rows)
        key = (name, chunk)
        if key not in self._maps:
            self._maps[key] = f.map(chunk, "serial")
        fm = self._maps[key]
        outs: dict[str, list[np.ndarray]] = {f.name_out(i): [] for i in range(f.n_out())}
        for start in range(0, rows, chunk):
            stop = min(start + chunk, rows)
            call = {}
            for k, a in args.items():
                if a.shape[1] == 1:
                    call[k] = a
                else:
                    part = a[:, start:stop]
                    if stop - start < chunk:  # pad the last chunk with its last case
                        part = np.concatenate([part, np.repeat(part[:, -1:], chunk - (stop - start), axis=1)], axis=1)
                    call[k] = part
            res = fm(**call)
            for i in range(f.n_out()):
                nm = f.name_out(i)
                r, c = f.size_out(i)
                # the mapped output is the horizontal concatenation of chunk r x c blocks
                full = np.asarray(res[nm].full()).reshape(r, c, chunk, order="F")
                outs[nm].append(np.moveaxis(full, 2, 0)[: stop - start])
        return {k: np.concatenate(v, axis=0) for k, v in outs.items()}

    def _single(self, name: str, q, **inputs) -> np.ndarray:
        qa, batch = self._q(q)
        out = self.evaluate(name, q=qa, **inputs)
        (val,) = out.values()
        return val if batch else val[0]

    # ------------------------------------------------------------------ model quantities
    def inertia(self, q) -> np.ndarray:
        """I*, kg m^2 (n x n, or N x n x n)."""
        return self._single("inertia", q)

    def inertia_power(self, q) -> np.ndarray:
        """P*, as an (n, n, n) array with ``P[j, k, l]`` (or N x n x n x n)."""
        qa, batch = self._q(q)
        p = self.evaluate("inertia_power", q=qa)["inertia_power"].reshape(-1, self.n, self.n, self.n)
        return p if batch else p[0]

    def gravity(self, q) -> np.ndarray:
        """Joint load holding the arm against gravity, (n,) or (N, n)."""
        return self._single("gravity", q)[..., 0]

    def contact_jacobian(self, q) -> np.ndarray:
        """G^{v_I}, (m, n) or (N, m, n)."""
        return self._single("contact_jacobian", q)

    def contact_hessian(self, q) -> np.ndarray:
        """H^{v_I} as an (m, n, n) array, ``H[:, k, l] = dG[:, k]/dphi_l`` (or N x m x n x n)."""
        qa, batch = self._q(q)
        h = self.evaluate("contact_hessian", q=qa)["contact_hessian"].reshape(-1, self.task_dim, self.n, self.n)
        return h if batch else h[0]

    def contact_position(self, q) -> np.ndarray:
        """Contact point in the base frame, m: (m,) or (N, m)."""
        return self._single("contact_position", q)[..., 0]

    def contact_orientation(self, q) -> np.ndarray:
        """Planar: contact link angle (rad, scalar or (N,)); spatial: rotation (3, 3) or (N, 3, 3)."""
        val = self._single("contact_orientation", q)
        return val[..., 0, 0] if self.planar else val

    def body_positions(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(frame origins, centres of mass) as (m, frames) and (m, links) arrays (leading N in batch)."""
        qa, batch = self._q(q)
        out = self.evaluate("body_positions", q=qa)
        o, c = out["frame_origins"], out["com_positions"]
        return (o, c) if batch else (o[0], c[0])

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """T = I* phi'' + phi'^T P* phi' + gravity, (n,) or (N, n)."""
        qa, batch = self._q(q)
        out = self.evaluate("inverse_dynamics", q=qa, qd=self._q(qd, "qd")[0], qdd=self._q(qdd, "qdd")[0])["tau"][..., 0]
        return out if batch else out[0]

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        qa, batch = self._q(q)
        out = self.evaluate("forward_dynamics", q=qa, qd=self._q(qd, "qd")[0], tau=self._q(tau, "tau")[0])["qdd"][..., 0]
        return out if batch else out[0]

    # ------------------------------------------------------------------ impulse
    def _restitution(self, e) -> float:
        e = float(e)
        if not 0.0 <= e <= 1.0:
            raise InputError(f"restitution: expected a coefficient in [0, 1], got {e}")
        return e

    def _flag(self, mobility: np.ndarray) -> np.ndarray:
        return mobility * self.total_mass * SINGULAR_RATIO <= 1.0

    def impulse(self, q, direction, speed: float = 0.6, workpiece_mass: float | str = math.inf, restitution: float = 0.0):
        """The impulse measure F_imp (eq. 19), N s: a float for one posture, (N,) for a batch.

        ``workpiece_mass`` is the chip's effective mass M_c in kg (``"soft"`` 0.35,
        ``"hard"`` 0.7, ``inf`` for a rigid wall, eq. 13). At a posture where the arm cannot
        move along n (see :meth:`impulse_report`) the rigid-wall impulse is ``inf``.
        """
        rep = self.impulse_report(q, direction, speed=speed, workpiece_mass=workpiece_mass, restitution=restitution, vector=False)
        return rep.impulse

    def impulse_report(
        self,
        q,
        direction,
        speed: float = 0.6,
        workpiece_mass: float | str = math.inf,
        restitution: float = 0.0,
        object_velocity=None,
        vector: bool = True,
    ) -> ImpulseReport:
        """Impulse, impulse vector, velocity jump, effective mass and the singularity flag.

        The contact moves at ``speed`` along ``direction`` (v_I = |v_I| n, eq. 19); the
        workpiece moves at ``object_velocity`` (default at rest, eq. 14).
        """
        qa, batch = self._q(q)
        rows = qa.shape[0]
        n = self._direction(direction, rows)
        speed = float(speed)
        if not math.isfinite(speed) or speed < 0:
            raise InputError(f"speed: expected a non-negative finite speed in m/s, got {speed}")
        e = self._restitution(restitution)
        inv_mc = workpiece_inverse_mass(workpiece_mass)
        out = self.evaluate("impulse", q=qa, direction=n, speed=speed, restitution=e, workpiece_inverse_mass=inv_mc)
        mob = out["mobility"].reshape(rows)
        imp = out["impulse"].reshape(rows)
        singular = self._flag(mob)
        with np.errstate(divide="ignore"):
            meff = np.where(singular, np.inf, 1.0 / np.where(singular, 1.0, mob))
        if inv_mc == 0.0:
            imp = np.where(singular, np.inf if speed > 0 else 0.0, imp)
        else:
            # the rigid arm moves nothing along n: the workpiece's mass alone takes the blow
            imp = np.where(singular, (1 + e) * speed / inv_mc, imp)
        if vector:
            vc = np.zeros((1, self.task_dim)) if object_velocity is None else self._vec(object_velocity, rows, "object_velocity")
            vo = self.evaluate(
                "impulse_vector", q=qa, direction=n, velocity=speed * n, object_velocity=vc, restitution=e, workpiece_inverse_mass=inv_mc
            )
            jump = vo["velocity_jump"][..., 0]
            # v_I = |v_I| n: F~_I = -F_imp n (eq. 12); written so that inf * 0 stays 0
            with np.errstate(invalid="ignore"):
                fvec = np.where(n == 0.0, 0.0, -imp[:, None] * n)
            bad = singular & (inv_mc == 0.0)
            if np.any(bad):
                jump = np.where(bad[:, None], np.nan, jump)
        else:
            fvec = np.full((rows, self.task_dim), np.nan)
            jump = np.full((rows, self.n), np.nan)
        if batch:
            return ImpulseReport(imp, fvec, jump, meff, mob, singular)
        return ImpulseReport(float(imp[0]), fvec[0], jump[0], float(meff[0]), float(mob[0]), bool(singular[0]))

    def impulse_vector(self, q, direction, velocity, object_velocity=None, workpiece_mass: float | str = math.inf, restitution: float = 0.0):
        """Eq. (12): (F~_I on the arm, joint velocity jump of eq. 6) for a general contact velocity."""
        qa, batch = self._q(q)
        rows = qa.shape[0]
        n = self._direction(direction, rows)
        v = self._vec(velocity, rows, "velocity")
        vc = np.zeros((1, self.task_dim)) if object_velocity is None else self._vec(object_velocity, rows, "object_velocity")
        out = self.evaluate(
            "impulse_vector", q=qa, direction=n, velocity=v, object_velocity=vc,
            restitution=self._restitution(restitution), workpiece_inverse_mass=workpiece_inverse_mass(workpiece_mass),
        )
        fvec, jump = out["impulse_vector"][..., 0], out["velocity_jump"][..., 0]
        return (fvec, jump) if batch else (fvec[0], jump[0])

    def effective_mass(self, q, direction):
        """The arm's effective mass along n, 1 / (n^T G I*^-1 G^T n), kg (inf when singular)."""
        qa, batch = self._q(q)
        n = self._direction(direction, qa.shape[0])
        mob = self.evaluate("effective_mass", q=qa, direction=n)["mobility"].reshape(-1)
        with np.errstate(divide="ignore"):
            meff = np.where(self._flag(mob), np.inf, 1.0 / np.where(self._flag(mob), 1.0, mob))
        return meff if batch else float(meff[0])
