"""How much of the package three paths run: files and functions of impulsekit executed.

    .venv/bin/python bench/trace_paths.py

The paths a maintainer follows first: a derive (the five-bar closed chain), one impulse of a
loaded model, and a 4-start pinned posture optimisation on the human arm. Counted with
``sys.setprofile`` (every Python function call of the package's own files; tests and
site-packages left out). A count, not a time: the same on any machine for the same code.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    import impulsekit as ik
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import load_spec
    from impulsekit.optimize import Constraints, PostureOptimizer
    from impulsekit.optimize.regions import Point

    seen: dict[str, set[tuple[str, str]]] = {}
    current = [""]
    root = str(ROOT)

    def profile(frame, event, arg):
        if event == "call":
            f = frame.f_code.co_filename
            if f.startswith(root) and "/tests/" not in f and "/.venv/" not in f and "/bench/" not in f:
                seen.setdefault(current[0], set()).add((os.path.relpath(f, root), frame.f_code.co_name))

    with tempfile.TemporaryDirectory() as tmp:
        for path in ("derive", "load().impulse", "optimize"):
            current[0] = path
            sys.setprofile(profile)
            try:
                if path == "derive":
                    derive(load_spec(ROOT / "modeling" / "specs" / "five_bar.toml"), Path(tmp) / "m")
                elif path == "load().impulse":
                    ik.load("human_arm").impulse([0.3, 1.2, -0.2], [1, 0])
                else:
                    PostureOptimizer(ik.load("human_arm")).solve(Constraints(region=Point((0.5, -0.3))), starts=4)
            finally:
                sys.setprofile(None)
    print("| path | files | functions |\n|---|---|---|")
    for path, calls in seen.items():
        print(f"| {path} | {len({f for f, _ in calls})} | {len(calls)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
