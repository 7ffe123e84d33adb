"""Where the stroke OCP's time goes on a 7-joint arm (issue 26 item 5: profile first).

    .venv/bin/python bench/profile_trajectory.py                   # xArm7, 20 knots, exact Hessian and limited-memory
    .venv/bin/python bench/profile_trajectory.py --variants expand  # the NLP expanded to SX

The xArm7 of example-robot-data (tip link_eef) is derived into a temporary folder; the stroke is
x 0.35..0.65 m at y = -0.3 m (z = 0), the spec's limits, objective "total", posture policy
impulse_optimal (a 7-joint arm has no default). One JSON line per variant: build and solve time
(the solve includes the constant-speed comparison), IPOPT iterations, problem size, constraint
Jacobian non-zeros and density, the knot function's SX node count, IPOPT's wall time per callback,
and the dense check between knots (:mod:`impulsekit.optimize.trajectory_check`).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import casadi as ca  # noqa: E402

import impulsekit as ik  # noqa: E402
from impulsekit.optimize.trajectory import TrajectoryOptimizer, knot_functions  # noqa: E402

VARIANTS = {"exact": None, "lbfgs": {"ipopt.hessian_approximation": "limited-memory"}, "expand": {"expand": True}}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--knots", type=int, default=20)
    ap.add_argument("--variants", default="exact,lbfgs")
    ap.add_argument("--model", help="a derived model folder (default: the xArm7, derived here)")
    args = ap.parse_args()
    if args.model:
        m = ik.load(args.model)
    else:
        from impulsekit.modeling.derive import derive
        from impulsekit.modeling.spec import load_spec
        from tests.support.robots import robots_root

        out = Path(tempfile.mkdtemp()) / "xarm7"
        derive(load_spec(robots_root() / "xarm_description/urdf/xarm7.urdf", tip="link_eef"), out)
        m = ik.load(out)
    K = args.knots
    for variant in args.variants.split(","):
        t = time.perf_counter()
        opt = TrajectoryOptimizer(m, VARIANTS[variant])
        ocp = opt.ocp(K, "total", None, False, 1e-3)
        build = time.perf_counter() - t
        nlp = ocp._nlp
        jac = ca.jacobian(nlp["g"], nlp["x"]).sparsity()
        t = time.perf_counter()
        r = opt.solve(x=(0.35, 0.65), height=-0.3, knots=K, policy="impulse_optimal")
        solve = time.perf_counter() - t
        st = ocp.solver.stats()
        b = r.between_knots or {}
        print(json.dumps({"model": m.name, "joints": m.n, "knots": K, "variant": variant, "build_s": round(build, 2), "solve_s": round(solve, 2),
                          "status": r.status, "ipopt": st["return_status"], "iterations": st["iter_count"], "variables": ocp.n_z,
                          "constraints": ocp.n_g, "jacobian_nonzeros": jac.nnz(), "jacobian_density": round(jac.nnz() / (ocp.n_z * ocp.n_g), 4),
                          "knot_sx_nodes": knot_functions(m, None, 1e-3)[0].n_nodes(),
                          "t_wall_s": {k[7:]: round(v, 3) for k, v in st.items() if k.startswith("t_wall_nlp")},
                          "between_knots": {k: b.get(k) for k in ("line_distance_m", "cross_speed_m_s", "velocity_ratio", "torque_ratio")}}),
              flush=True)


if __name__ == "__main__":
    main()
