"""The stroke OCP's solve time, measured side by side in one run.

    .venv/bin/python bench/bench_trajectory.py

1. ``TrajectoryOptimizer(human_arm).solve(knots=40)`` from a cold start (building the NLP,
   the constant-speed comparison and the warm start included), target < 1 s;
2. a re-solve of the built problem at another height (nothing rebuilt), target < 0.2 s;
3. for scale, the existing static stroke NLP (``StrokeOptimizer``: 40 points, 1 start, no
   dynamics) on the same line; the ratios OCP / static are printed.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import impulsekit as ik  # noqa: E402
from impulsekit.optimize import StrokeOptimizer, TrajectoryOptimizer  # noqa: E402


def main() -> None:
    m = ik.load("human_arm")
    line = (0.40, 0.65)
    t = time.perf_counter()
    opt = TrajectoryOptimizer(m)
    r = opt.solve(x=line, height=-0.3, knots=40)
    cold = time.perf_counter() - t
    warm = []
    for h in (-0.32, -0.28, -0.35):
        t = time.perf_counter()
        r2 = opt.solve(x=line, height=h, knots=40, compare=False)
        warm.append(time.perf_counter() - t)
    t = time.perf_counter()
    so = StrokeOptimizer(m)
    s = so.solve(line, 40, (-0.3, -0.3), starts=1)
    static = time.perf_counter() - t
    print(f"OCP 40 knots, cold (build + compare + solve): {cold:.3f} s ({r.status}, {r.iterations} iterations)  target < 1 s")
    print(f"OCP 40 knots, re-solve median of 3:           {statistics.median(warm):.3f} s ({r2.status})  target < 0.2 s")
    print(f"static stroke NLP, 40 points, 1 start, cold:  {static:.3f} s ({s.status})")
    print(f"ratio cold OCP / static: {cold / static:.2f}; re-solve OCP / static: {statistics.median(warm) / static:.2f}")


if __name__ == "__main__":
    main()
