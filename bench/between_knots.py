"""The stroke between its knots: the dense check's figures on the human arm, the dual arm and a UR5.

    .venv/bin/python bench/between_knots.py            # human arm and dual arm
    .venv/bin/python bench/between_knots.py --ur5      # and the UR5 of example-robot-data (derived into a temp folder)
    .venv/bin/python bench/between_knots.py --collocate 0,1,2   # other numbers of interior instants side by side

Each row: one cold ``TrajectoryOptimizer(model, collocate=C).solve`` (a new optimiser: build, comparison,
start, solve) and its ``between_knots`` figures (:mod:`impulsekit.optimize.trajectory_check`, 20 points
per segment along the result's own spline), for C = 0 (rows at the knots only, the transcription
before issue 26 item 2) and the default :data:`~impulsekit.optimize.trajectory.COLLOCATE`, side by
side in one run; "x first C" is the solve time over the first row's of the same stroke. The fix must bring the figures under
1e-6 m and 1 + 1e-6 of the limits.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import impulsekit as ik  # noqa: E402
from impulsekit.optimize import TrajectoryOptimizer  # noqa: E402
from impulsekit.optimize.trajectory import COLLOCATE  # noqa: E402
from impulsekit.optimize.trajectory_check import check_result  # noqa: E402

CASES = [
    ("human_arm", "15 knots, x 0.40..0.60", {"x": (0.40, 0.60), "knots": 15}),
    ("human_arm", "40 knots (the default)", {"knots": 40}),
    ("human_arm", "40 knots, --rest", {"knots": 40, "rest": True}),
    ("dual_arm", "10 knots, x 0.40..0.60", {"x": (0.40, 0.60), "knots": 10}),
]
UR5 = ("ur5", "12 knots, wrist joints fixed at 0", {"knots": 12, "policy": "fix:arm/wrist_1_joint=0,fix:arm/wrist_2_joint=0,fix:arm/wrist_3_joint=0"})


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ur5", action="store_true")
    ap.add_argument("--collocate", default=f"0,{COLLOCATE}", help="interior instants per segment to compare, e.g. 0,1,2 (first: the x-ratio's base)")
    args = ap.parse_args()
    models = {}
    cases = list(CASES)
    if args.ur5:
        from impulsekit.modeling.derive import derive
        from impulsekit.modeling.spec import load_spec
        from tests.support.robots import robots_root

        out = Path(tempfile.mkdtemp()) / "ur5"
        derive(load_spec(robots_root() / "ur_description/urdf/ur5_robot.urdf", tip="tool0"), out)
        models["ur5"] = ik.load(out)
        cases.append(UR5)
    print("| model | stroke | C | status | s | x first C | off the line, m | across, m/s | min speed along, m/s | joint speed / limit | torque / limit | holds |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, label, kw in cases:
        m = models.get(name) or models.setdefault(name, ik.load(name))
        base = None
        for c in (int(v) for v in args.collocate.split(",")):
            t = time.perf_counter()
            r = TrajectoryOptimizer(m, collocate=c).solve(**kw)
            s = time.perf_counter() - t
            base = base or s
            b = r.between_knots
            if b is None:
                print(f"| {name} | {label} | {c} | {r.status} | {s:.2f} | {s / base:.2f} | | | | | | |")
                continue
            print(f"| {name} | {label} | {c} | {r.status} | {s:.2f} | {s / base:.2f} | {b['line_distance_m']:.2g} | {b['cross_speed_m_s']:.2g} | "
                  f"{b['min_forward_speed_m_s']:.3g} | {b['velocity_ratio']:.7f} | {b['torque_ratio']:.7f} | {check_result(m, r).holds()} |", flush=True)


if __name__ == "__main__":
    main()
