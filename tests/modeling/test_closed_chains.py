"""Closed chains: the reduced model against full-coordinate formulations.

The full-coordinate inertia and contact Jacobian come from the same chains derived without
their closures (a serial multi-chain model, itself checked against Pinocchio elsewhere);
the closure Jacobian is checked against finite differences of the closure residual.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.assembly import Assembler
from impulsekit.core.errors import SpecError
from impulsekit.modeling.derive import derive
from impulsekit.modeling.spec import load_spec, parse_spec
from tests.support import randomarms as ra

SPECS = Path(__file__).resolve().parents[2] / "modeling" / "specs"
PLANAR = ["five_bar", "dual_arm", "rrr3"]


def _spatial_pair_spec(tmp: Path) -> dict:
    """Two copies of a random 3-joint spatial arm, bases 0.06 m apart, tips pinned together."""
    arm = ra.spatial_arm(21, n=3, prismatic=0, fixed=False, massless=False, tool=False)
    urdf = arm.urdf_path()
    return {
        "name": "spatial_pair",
        "gravity": [0, 0, -9.81],
        "chain": [
            {"name": "left", "urdf": str(urdf)},
            {"name": "right", "urdf": str(urdf), "base": {"xyz": [0.06, 0.0, 0.0]}},
        ],
        "closure": [{"type": "point", "a": {"chain": "left", "link": arm.contact_link, "xyz": list(arm.contact_xyz)},
                     "b": {"chain": "right", "link": arm.contact_link, "xyz": list(arm.contact_xyz)}}],
        "contact": {"chain": "left", "link": arm.contact_link, "xyz": list(arm.contact_xyz)},
    }


class Pair:
    """A closed model and the same chains without their closures."""

    def __init__(self, data: dict, tmp: Path, name: str):
        spec = parse_spec(data, f"{name}.toml", base_dir=tmp)
        self.closed = ik.load(derive(spec, tmp / name))
        free = {k: v for k, v in data.items() if k not in ("closure", "independent")}
        self.open = ik.load(derive(parse_spec(free, f"{name}_open.toml", base_dir=tmp), tmp / f"{name}_open"))
        c = self.closed.manifest["closure"]
        self.ia, self.ip = c["independent_index"], c["dependent_index"]
        self.asm = Assembler(self.closed.function("closure"), self.ia, self.ip, c["reference"])

    def postures(self, rng, count: int) -> np.ndarray:
        ref = np.array(self.closed.manifest["closure"]["reference"])
        qa = ref[self.ia] + rng.normal(scale=0.05, size=(count, len(self.ia)))
        a = self.asm.assemble(qa)
        assert a.assembled.sum() >= count // 2, "the test postures should mostly assemble"
        return a.joints[a.assembled & ~a.singular]

    def f(self, name: str, joints, **kw):
        return self.closed.evaluate(name, joints=joints, **kw)


@pytest.fixture(scope="module")
def pairs(tmp_path_factory) -> dict[str, Pair]:
    tmp = tmp_path_factory.mktemp("closed")
    out = {}
    for name in PLANAR:
        data = tomllib.loads((SPECS / f"{name}.toml").read_text())
        out[name] = Pair(data, tmp, name)
    out["spatial_pair"] = Pair(_spatial_pair_spec(tmp), tmp, "spatial_pair")
    return out


ALL = PLANAR + ["spatial_pair"]


@pytest.mark.parametrize("name", ALL)
def test_closure_holds_after_assembly_and_jacobian_matches_differences(pairs, name):
    p = pairs[name]
    rng = np.random.default_rng(1)
    J = p.postures(rng, 40)
    assert np.all(p.asm.check(J) < 1e-10)
    phi = J[0]
    out = p.f("closure", phi)
    A = out["jacobian"][0]
    eps = 1e-6
    fd = np.column_stack([(p.f("closure", phi + eps * e)["residual"][0] - p.f("closure", phi - eps * e)["residual"][0]).ravel() / (2 * eps)
                          for e in np.eye(len(phi))])
    np.testing.assert_allclose(A, fd, atol=1e-7)


@pytest.mark.parametrize("name", ALL)
def test_impulse_equals_a_lagrange_multiplier_solve(pairs, name):
    """Full coordinates, closure rows stacked with the contact row (and the chip as a body)."""
    p = pairs[name]
    rng = np.random.default_rng(2)
    m = p.closed.task_dim
    for phi in p.postures(rng, 10)[:5]:
        I = p.open.inertia(phi)
        G = p.open.contact_jacobian(phi)
        A = p.f("closure", phi)["jacobian"][0]
        k, N = A.shape
        for e, mc in ((0.0, 0.35), (0.5, 2.0), (0.0, math.inf)):
            n = rng.normal(size=m)
            n /= np.linalg.norm(n)
            speed = 0.6
            # unknowns: dphi' (N), closure impulses (k), contact impulse F along n on the arm
            K = np.zeros((N + k + 1, N + k + 1))
            K[:N, :N] = I
            K[:N, N:N + k] = -A.T
            K[:N, -1] = -(G.T @ n)
            K[N:N + k, :N] = A
            K[-1, :N] = n @ G
            K[-1, -1] = 0.0 if math.isinf(mc) else 1.0 / mc  # the chip: dv_c = -F / M_c
            rhs = np.zeros(N + k + 1)
            rhs[-1] = -(1 + e) * speed
            sol = np.linalg.solve(K, rhs)
            F = sol[-1]
            got = p.f("impulse", phi, direction=n, speed=speed, restitution=e, workpiece_inverse_mass=0.0 if math.isinf(mc) else 1 / mc)
            assert float(got["impulse"][0, 0, 0]) == pytest.approx(abs(F), rel=1e-9)
            vec = p.f("impulse_vector", phi, direction=n, velocity=speed * n, object_velocity=np.zeros(m), restitution=e,
                      workpiece_inverse_mass=0.0 if math.isinf(mc) else 1 / mc)
            np.testing.assert_allclose(vec["joint_velocity_jump"][0].ravel(), sol[:N], rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("name", ALL)
def test_joint_hessian_matches_differences_of_the_joint_jacobian(pairs, name):
    p = pairs[name]
    rng = np.random.default_rng(3)
    phi = p.postures(rng, 6)[0]
    na = len(p.ia)
    out = p.f("joint_kic", phi)
    G, H = out["joint_jacobian"][0], out["joint_hessian"][0]
    eps = 1e-6
    for c in range(na):
        def G_at(sign, c=c):
            qa = phi[p.ia].copy()
            qa[c] += sign * eps
            j = p.asm.assemble(qa, guess=phi).joints[0]
            return p.f("joint_kic", j)["joint_jacobian"][0]
        dG = (G_at(1) - G_at(-1)) / (2 * eps)
        Hc = H.reshape(len(phi), na, na)[:, :, c]  # column b*na + c holds H_{:bc}
        np.testing.assert_allclose(Hc, dG, atol=1e-6 * max(1, np.abs(dG).max()))
    # identity rows for the independent joints
    np.testing.assert_allclose(G[p.ia], np.eye(na))


@pytest.mark.parametrize("name", ALL)
def test_reduced_inertia_is_the_kinetic_energy_of_the_assembled_mechanism(pairs, name):
    p = pairs[name]
    rng = np.random.default_rng(4)
    for phi in p.postures(rng, 6)[:3]:
        qad = rng.normal(size=len(p.ia))
        h = 1e-6
        plus = p.asm.assemble(phi[p.ia] + h * qad, guess=phi).joints[0]
        minus = p.asm.assemble(phi[p.ia] - h * qad, guess=phi).joints[0]
        phid = (plus - minus) / (2 * h)  # the mechanism's joint velocities, by finite differences
        ke_full = 0.5 * phid @ p.open.inertia(phi) @ phid
        ke_red = 0.5 * qad @ p.f("inertia", phi)["inertia"][0] @ qad
        assert ke_red == pytest.approx(ke_full, rel=1e-7)


def test_independent_set_invariance(tmp_path):
    """Impulse, effective mass and the inertia power's bias force agree between two valid sets."""
    data = tomllib.loads((SPECS / "dual_arm.toml").read_text())
    a = Pair(data, tmp_path, "dual_a")
    data_b = dict(data, independent=["right/shoulder", "right/elbow", "right/wrist"])
    b = Pair(data_b, tmp_path, "dual_b")
    rng = np.random.default_rng(5)
    for phi in a.postures(rng, 8)[:4]:
        assert b.asm.check(phi)[0] < 1e-10
        n = np.array([1.0, 0.0])
        kw = dict(direction=n, speed=0.6, restitution=0.0, workpiece_inverse_mass=1 / 0.35)
        ia_ = float(a.f("impulse", phi, **kw)["impulse"][0, 0, 0])
        ib_ = float(b.f("impulse", phi, **kw)["impulse"][0, 0, 0])
        assert ia_ == pytest.approx(ib_, rel=1e-10)
        ma = float(a.f("effective_mass", phi, direction=n)["effective_mass"][0, 0, 0])
        mb = float(b.f("effective_mass", phi, direction=n)["effective_mass"][0, 0, 0])
        assert ma == pytest.approx(mb, rel=1e-10)
        # bias forces: T_a = J^T T_b for the same motion with phi_a'' = 0, J = d phi_b / d phi_a
        Ga = a.f("joint_kic", phi)
        G, H = Ga["joint_jacobian"][0], Ga["joint_hessian"][0]
        na = len(a.ia)
        qa_d = rng.normal(size=na)
        J = G[b.ia]  # rows of the b joints
        qb_d = J @ qa_d
        qb_dd = H.reshape(len(phi), na, na)[b.ia] @ qa_d @ qa_d
        Pa = a.f("inertia_power", phi)["inertia_power"][0].reshape(na, na, na)
        Pb = b.f("inertia_power", phi)["inertia_power"][0].reshape(na, na, na)
        Ib = b.f("inertia", phi)["inertia"][0]
        Ta = np.einsum("jkl,k,l->j", Pa, qa_d, qa_d)
        Tb = Ib @ qb_dd + np.einsum("jkl,k,l->j", Pb, qb_d, qb_d)
        np.testing.assert_allclose(Ta, J.T @ Tb, rtol=1e-8, atol=1e-10)


# ----------------------------------------------------------------------------- bad closures


def _five_bar() -> dict:
    return tomllib.loads((SPECS / "five_bar.toml").read_text())


def _expect(data: dict, pattern: str, tmp_path: Path) -> None:
    with pytest.raises(SpecError) as info:
        derive(parse_spec(data, "bad.toml", base_dir=tmp_path), tmp_path / "out")
    assert any(__import__("re").search(pattern, line) for line in info.value.lines()), info.value.lines()
    assert not (tmp_path / "out").exists()


def test_closure_that_does_not_assemble(tmp_path):
    d = _five_bar()
    d["chain"][1]["base"] = {"xyz": [2.0, 0, 0]}
    _expect(d, r"closure: expected closures that assemble within the joint limits, got no posture closing the loops", tmp_path)


def test_wrong_number_of_independent_joints(tmp_path):
    d = _five_bar()
    d["independent"] = ["left/base"]
    _expect(d, r"independent: expected 2 joints \(the mobility: 4 joints - rank 2 of the closure Jacobian", tmp_path)


def test_singular_independent_choice_names_joints_and_suggests_a_valid_set(tmp_path):
    d = _five_bar()
    # a tool joint beyond the pinned tip: it cannot help close the loop
    d["chain"][0]["link"].append({"name": "tool", "joint": {"name": "tool", "type": "revolute", "axis": [0, 0, 1], "xyz": [0.25, 0, 0]},
                                  "mass": 0.1, "com": [0.02, 0, 0], "inertia": [1e-5]})
    d["independent"] = ["left/base", "right/base", "right/knee"]
    _expect(d, r"independent: .*A_p is singular for the dependent joints left/knee, left/tool; a valid set is ", tmp_path)


def test_over_constrained_loop(tmp_path):
    d = _five_bar()
    d["closure"].append(dict(d["closure"][0]))  # the same pin twice
    d["independent"] = ["left/base"]
    _expect(d, r"closure: expected independent closure equations \(4 rows, as many as their rank\), got rank 2", tmp_path)


def test_closure_on_a_missing_link():
    d = _five_bar()
    d["closure"][0]["b"]["link"] = "nowhere"
    with pytest.raises(SpecError, match=r"closure\[0\]\.b\.link: expected a link of chain 'right'"):
        parse_spec(d, "bad.toml")


def test_bundled_closed_specs_validate():
    for name in PLANAR:
        spec = load_spec(SPECS / f"{name}.toml")
        assert spec.closures and spec.independent
