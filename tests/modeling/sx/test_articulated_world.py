"""The articulated-body impulse (impulsekit.modeling.sx.articulated_world) against independent formulations.

* Pinocchio: ``n^T J M^-1 J^T n`` and ``M^-1 J^T d`` from ``crba`` and the contact frame's
  Jacobian, on seeded random spatial chains of 3 to 20 joints (revolute and prismatic joints,
  fixed joints, massless links, a contact on a middle link with bodies outboard of it).
* The sympy Lagrangian of random planar arms (tests/support/randomarms.py), I* and G differentiated by sympy.
* The LDL^T form the derive also builds (same symbolic model, the explicit I*): every output of
  ``impulse``, ``impulse_vector`` and ``effective_mass`` agrees, and the cheaper form is chosen.

The recursion needs only the kinematics, so the large chains are built without the symbolic
I* and P* (whose derivation grows as n^4).
"""

from __future__ import annotations

import dataclasses
import json

import casadi as ca
import numpy as np
import pytest

from impulsekit.modeling.spec import load_spec
from impulsekit.modeling.sx import articulated_world as articulated
from impulsekit.modeling.sx.translate import Translator
from impulsekit.modeling.symbolic.kinematics import ArmKinematics
from tests.support import randomarms as ra

TOL = 1e-10


def _recursion(kin: ArmKinematics) -> ca.Function:
    q = ca.SX.sym("q", kin.n)
    d = ca.SX.sym("d", kin.m)
    tr = Translator({kin.q[i]: q[i] for i in range(kin.n)}, kin.ladder.defs)
    art = articulated.articulated_impulse(kin, tr, d)
    return ca.Function("art", [q, d], [art.mobility, art.response], {"cse": True})


def _rel(got, want) -> float:
    got, want = np.ravel(np.asarray(got, dtype=float)), np.ravel(np.asarray(want, dtype=float))
    return float(np.max(np.abs(got - want)) / np.max(np.abs(want)))


def _reference(I: np.ndarray, G: np.ndarray, d: np.ndarray) -> tuple[float, np.ndarray]:
    w = G.T @ d
    x = np.linalg.solve(I, w)
    return float(w @ x) / float(d @ d), x


SPATIAL = {
    # id: (spatial_arm keywords, contact link override or None, postures)
    "n3": (dict(seed=501, n=3, prismatic=1, fixed=True, massless=True, tool=True), None, 2),
    "n7_mid_contact": (dict(seed=502, n=7, prismatic=2, fixed=True, massless=True, tool=True), "link4", 2),
    "n12": (dict(seed=503, n=12, prismatic=3, fixed=True, massless=True, tool=False), None, 1),
    "n20": (dict(seed=504, n=20, prismatic=4, fixed=True, massless=True, tool=True), None, 1),
}


@pytest.mark.parametrize("case", sorted(SPATIAL))
def test_spatial_mobility_and_response_match_pinocchio(case):
    """Random spatial chains, 3 to 20 joints: mobility and I*^-1 G^T d against Pinocchio's crba and frame Jacobian, to 1e-10."""
    kw, contact_link, count = SPATIAL[case]
    arm = ra.spatial_arm(**kw)
    assert "prismatic" in arm.joint_types and "revolute" in arm.joint_types
    spec = load_spec(arm.urdf_path(), **arm.derive_kwargs())
    if contact_link is not None:  # the whole chain, the contact on a middle link: bodies outboard add inertia, no force
        arm = dataclasses.replace(arm, contact_link=contact_link)
        spec = dataclasses.replace(spec, contact=dataclasses.replace(spec.contact, link=contact_link))
    f = _recursion(ArmKinematics(spec))
    pin = ra.PinocchioArm(arm)
    rng = np.random.default_rng(kw["seed"])
    for q in arm.random_q(rng, count):
        d = rng.normal(size=3)
        mob, x = _reference(pin.inertia(q), pin.contact_jacobian(q), d)
        got_mob, got_x = f(q, d)
        assert _rel(got_mob, mob) <= TOL, f"{case}: mobility {float(got_mob)!r} vs Pinocchio {mob!r}"
        assert _rel(got_x, x) <= TOL, f"{case}: I*^-1 G^T d differs from Pinocchio's"


@pytest.mark.parametrize("case", ["planar3", "planar4"])
def test_planar_mobility_and_response_match_the_lagrangian(case):
    """Random planar arms (revolute +-z, in-plane prismatic, a fixed joint): against the sympy Lagrangian's I* and G."""
    arm = ra.planar_arm(**ra.PLANAR_CASES[case])  # the cases other tests use: their Lagrangian is built once per process
    f = _recursion(ArmKinematics(load_spec(arm.toml_path())))
    ref = arm.lagrangian()
    rng = np.random.default_rng(arm.seed)
    for q in arm.random_q(rng, 2):
        d = rng.normal(size=2)
        mob, x = _reference(ref.inertia(q), ref.contact_jacobian(q), d)
        got_mob, got_x = f(q, d)
        assert _rel(got_mob, mob) <= TOL and _rel(got_x, x) <= TOL


# ----------------------------------------------------------------------------- against the LDL^T form


def _both_forms(spec):
    """The three impulse rows of the derive's table in both forms, as casadi functions."""
    from impulsekit.modeling.sx.functions import function_table
    from impulsekit.modeling.symbolic.kic import SymbolicArm

    arm = SymbolicArm(spec)
    captured = {}
    real = articulated.choose_forms

    def spy(kin, tr, sym, table):
        captured["ldl"] = {row[0]: row for row in table if row[0] in articulated.FORMS_BY_FUNCTION}
        art = articulated.articulated_impulse(kin, tr, sym["direction"])
        captured["art"] = {k: (k, r[1], articulated._articulated_outputs(k, art, sym, r[2])) for k, r in captured["ldl"].items()}
        if articulated.local_applies(kin):  # spatial: the scalar entries' body-frame form
            local = articulated.ArticulatedImpulse(articulated.local_mobility(kin, tr, sym["direction"]), art.response, art.d_sq)
            captured["local"] = {k: (k, r[1], articulated._articulated_outputs(k, local, sym, r[2])) for k, r in captured["ldl"].items()
                                 if k in articulated.LOCAL_FUNCTIONS}
        out = real(kin, tr, sym, table)
        captured["chosen"] = {row[0]: row for row in out if len(row) == 4}
        return out

    articulated.choose_forms = spy
    try:
        from impulsekit.modeling.sx import functions

        functions.choose_forms = spy
        function_table(arm)
    finally:
        articulated.choose_forms = real
        functions.choose_forms = real

    def fn(row):
        name, ins, outs = row[:3]
        return ca.Function(name, [x for _, x, _ in ins], [y for _, y, _ in outs], {"cse": True})

    forms = [f for f in ("ldl", "art", "local") if f in captured]
    return {k: {form: fn(captured[form][k]) for form in forms if k in captured[form]} for k in articulated.FORMS_BY_FUNCTION}, captured["chosen"]


@pytest.mark.parametrize("which", ["spatial5", "planar4"])
def test_both_forms_agree_and_the_cheaper_is_chosen(which):
    """impulse, impulse_vector, effective_mass: each recursion equals the LDL^T form to 1e-10; the choice is the smallest function.

    Spatial models also build the body-frame recursion for impulse and effective_mass
    (:mod:`impulsekit.modeling.sx.articulated_body`); ties keep the earlier of LDL^T,
    world-axes recursion, body frames.
    """
    if which == "spatial5":
        arm = ra.spatial_arm(seed=521, n=5, prismatic=1, fixed=True, massless=True, tool=True)
        spec, m = load_spec(arm.urdf_path(), **arm.derive_kwargs()), 3
    else:
        arm = ra.planar_arm(622, n=4, prismatic=1, fixed=True)
        spec, m = load_spec(arm.toml_path()), 2
    funcs, chosen = _both_forms(spec)
    rng = np.random.default_rng(9)
    for q in arm.random_q(rng, 2):
        d, v, vc = rng.normal(size=m), rng.normal(size=m), rng.normal(size=m)
        args = {"impulse": (q, d, 0.7, 0.3, 1 / 0.35), "impulse_vector": (q, d, v, vc, 0.3, 1 / 0.35), "effective_mass": (q, d)}
        for name, pair in funcs.items():
            for other in set(pair) - {"ldl"}:
                for k in range(pair["ldl"].n_out()):
                    want, got = pair["ldl"](*args[name])[k], pair[other](*args[name])[k]
                    assert _rel(got, want) <= TOL, f"{which} {name} ({other}) output {pair['ldl'].name_out(k)}"
    labels = {"ldl": articulated.FORM_LDL, "art": articulated.FORM_ARTICULATED, "local": articulated.FORM_LOCAL}
    for name, pair in funcs.items():
        counts = [(pair[f].n_instructions(), i, labels[f]) for i, f in enumerate(("ldl", "art", "local")) if f in pair]
        assert chosen[name][3] == min(counts)[2], (name, counts, chosen[name][3])
    if which == "spatial5":
        assert set(funcs["impulse"]) == {"ldl", "art", "local"}


def test_recursion_grows_linearly_with_the_joints():
    """O(n): the mobility's instruction count per joint at 20 joints is at most 1.3 times that at 10 (the LDL^T of I* grows as n^3)."""
    counts = {}
    for n in (10, 20):
        arm = ra.spatial_arm(seed=530 + n, n=n, prismatic=2, fixed=True, massless=True, tool=True)
        kin = ArmKinematics(load_spec(arm.urdf_path(), **arm.derive_kwargs()))
        q, d = ca.SX.sym("q", n), ca.SX.sym("d", 3)
        tr = Translator({kin.q[i]: q[i] for i in range(n)}, kin.ladder.defs)
        mob = articulated.articulated_impulse(kin, tr, d, response=False).mobility
        counts[n] = ca.Function("m", [q, d], [mob], {"cse": True}).n_instructions()
    assert counts[20] / 20 <= 1.3 * counts[10] / 10, counts


def test_bundled_manifests_record_the_form():
    """The manifest's entry names the form: the planar human arm's impulse by the recursion, a closed chain's by its reduced LDL^T."""
    from pathlib import Path

    import impulsekit.generated as gen

    root = Path(gen.__file__).parent
    human = json.loads((root / "human_arm" / "manifest.json").read_text())["functions"]
    closed = json.loads((root / "five_bar" / "manifest.json").read_text())["functions"]
    for name in articulated.FORMS_BY_FUNCTION:
        assert human[name]["form"] in (articulated.FORM_ARTICULATED, articulated.FORM_LDL)
        assert closed[name]["form"] == articulated.FORM_LDL
    assert human["impulse"]["form"] == articulated.FORM_ARTICULATED
    assert "form" not in human["inertia"]


def test_parents_must_come_first():
    """The recursion refuses bodies listed before their parent (it walks the list leaves to base)."""
    arm = ra.spatial_arm(seed=540, n=3, prismatic=0, fixed=False, massless=False, tool=False)
    kin = ArmKinematics(load_spec(arm.urdf_path(), **arm.derive_kwargs()))
    kin.bodies[0].parent = 2
    q, d = ca.SX.sym("q", 3), ca.SX.sym("d", 3)
    tr = Translator({kin.q[i]: q[i] for i in range(3)}, kin.ladder.defs)
    with pytest.raises(ValueError, match="comes before its parent"):
        articulated.articulated_impulse(kin, tr, d)


def test_recursion_applies_only_to_one_coordinate_per_joint():
    """A joint type without a single axis, or a coordinate shared by two joints, keeps the LDL^T form."""
    arm = ra.spatial_arm(seed=541, n=3, prismatic=1, fixed=True, massless=False, tool=True)
    kin = ArmKinematics(load_spec(arm.urdf_path(), **arm.derive_kwargs()))
    assert articulated.recursion_applies(kin)
    moving = [b for b in kin.bodies if b.joint is not None]
    moving[1].joint = dataclasses.replace(moving[1].joint, index=moving[0].joint.index)
    assert not articulated.recursion_applies(kin)
    moving[1].joint = dataclasses.replace(moving[1].joint, index=1, type="planar")
    assert not articulated.recursion_applies(kin)
