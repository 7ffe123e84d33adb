"""The MuJoCo Menagerie arms of tests/data/mjcf derived from MJCF, against MuJoCo and Pinocchio.

For each arm: the moving joints, the derive time, and the worst error over random postures
within the joint ranges (joints off the chain at qpos0) of I* (armature included), the contact
point's Jacobian, the gravity load and the effective mass along a random direction, against
MuJoCo's mj_fullM / mj_jac / qfrc_bias and against Pinocchio's buildModelFromMJCF.

    .venv/bin/python bench/bench_mjcf.py [--postures N]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

ARMS = [  # file, contact body, contact point in its frame
    ("franka_emika_panda/panda.xml", "hand", (0.0, 0.0, 0.1)),
    ("universal_robots_ur5e/ur5e.xml", "wrist_3_link", (0.0, 0.1, 0.0)),
    ("kuka_iiwa_14/iiwa14.xml", "link7", (0.0, 0.0, 0.05)),
    ("trs_so_arm100/so_arm100.xml", "Fixed_Jaw", (0.0, -0.05, 0.0)),
    ("ufactory_xarm7/xarm7.xml", "link7", (0.0, 0.0, 0.05)),
]


def worst(model, ref, body: str, xyz, postures: int, seed: int, up_to_rotation: bool = False) -> float:
    """The largest error, relative to each quantity's largest entry (at least 1), over random postures.

    I*, the contact Jacobian G, the gravity load and the effective mass along a random unit
    direction; ``up_to_rotation`` compares G^T G instead of G and leaves out the effective mass
    (Pinocchio 3's MJCF reader drops the orientation of a jointless body on the world, e.g.
    ur5e's ``base quat``, which turns the whole arm about the vertical: M and gravity keep, G turns).
    """
    rng = np.random.default_rng(seed)
    lo, hi = model.limits[:, 0], model.limits[:, 1]
    lo, hi = np.where(np.isfinite(lo), lo, -np.pi), np.where(np.isfinite(hi), hi, np.pi)
    err = 0.0
    for _ in range(postures):
        q = rng.uniform(lo, hi)
        r = ref.at(q, body, xyz)
        got = {name: getattr(model, name)(q) for name in ("inertia", "contact_jacobian", "gravity")}
        if up_to_rotation:
            got["contact_jacobian"] = got["contact_jacobian"].T @ got["contact_jacobian"]
            r["contact_jacobian"] = r["contact_jacobian"].T @ r["contact_jacobian"]
        for name, v in got.items():
            err = max(err, float(np.abs(v - r[name]).max() / max(1.0, np.abs(r[name]).max())))
        if not up_to_rotation:
            n = rng.normal(size=3)
            n /= np.linalg.norm(n)
            J, M = r["contact_jacobian"], r["inertia"]
            want = 1.0 / float(n @ J @ np.linalg.solve(M, J.T) @ n)
            err = max(err, abs(model.effective_mass(q, n) - want) / want)
    return err


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--postures", type=int, default=20)
    args = ap.parse_args()
    import impulsekit as ik
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import load_spec
    from tests.support.mjref import MujocoArm, PinocchioArm

    data = ROOT / "tests" / "data" / "mjcf"
    print(f"| arm | joints | armature (kg m^2) | derive (s) | worst vs MuJoCo (M, G, gravity, effective mass) | worst vs Pinocchio (M, G^T G, gravity) |  ({args.postures} postures)")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for rel, body, xyz in ARMS:
            t0 = time.perf_counter()
            spec = load_spec(data / rel, contact_link=body, contact_xyz=xyz)
            model = ik.load(derive(spec, Path(tmp) / spec.name))
            dt = time.perf_counter() - t0
            names = [j.split("/", 1)[1] for j in model.joints]
            mj = MujocoArm(data / rel, names)
            pn = PinocchioArm(data / rel, names)
            e_mj = worst(model, mj, body, xyz, args.postures, 1)
            e_pin = worst(model, pn, body, xyz, args.postures, 1, up_to_rotation=True)
            arm = sorted(set(spec.armatures))
            print(f"| {rel.split('/')[1]} | {len(model.joints)} | {', '.join(f'{a:g}' for a in arm)} | {dt:.2f} | {e_mj:.1e} | {e_pin:.1e} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
