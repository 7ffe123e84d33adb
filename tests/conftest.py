"""Shared fixtures: models are derived once per session into a temporary directory."""

from __future__ import annotations

import atexit
import os
import shutil
import sys
import tempfile
from pathlib import Path

# One BLAS thread per process: the suite already runs a worker per core (-n auto), and two
# multi-threaded OpenBLAS processes on two cores spin against each other (40 s of CPU of a
# 320 s run went to that). Set before numpy loads here, and inherited by every subprocess.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
if "numpy" in sys.modules:  # pragma: no cover - a plugin imported numpy first
    print("tests/conftest.py: numpy was imported before OPENBLAS_NUM_THREADS=1 could apply", file=sys.stderr)

# Every compiled library of the session in a cache of its own: one that the developer's
# ~/.cache/impulsekit holds fresh would otherwise serve the default API's batches
# (impulsekit.backends), and a result would depend on what the machine compiled before.
os.environ["IMPULSEKIT_CACHE"] = tempfile.mkdtemp(prefix="impulsekit-test-cache-")
atexit.register(shutil.rmtree, os.environ["IMPULSEKIT_CACHE"], True)

import pytest  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "modeling" / "specs"


@pytest.fixture(scope="session")
def derive_spec(tmp_path_factory):
    """derive_spec(path_or_text, name=None) -> ik.Model, derived into a session temp dir (cached)."""
    import impulsekit as ik
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import load_spec

    cache: dict = {}
    root = tmp_path_factory.mktemp("derived")

    def _derive(spec_path: str | Path, **kw):
        key = (str(spec_path), tuple(sorted(kw.items())))
        if key not in cache:
            spec = load_spec(spec_path, **kw)
            out = root / f"{spec.name}_{len(cache)}"
            derive(spec, out)
            cache[key] = ik.load(out)
        return cache[key]

    return _derive


@pytest.fixture(scope="session")
def human_arm():
    import impulsekit as ik
    return ik.load("human_arm")


@pytest.fixture(scope="session")
def testbed():
    import impulsekit as ik
    return ik.load("testbed")


# The longest test files, longest first (seconds on a quiet 2-core machine, `--durations=0`).
# pytest-xdist's --dist loadfile hands whole files to the workers in collection order, so a
# long file collected last leaves the other worker idle at the end (35 s of a 190 s run);
# collected first, the rest fills in around them. Only the order changes.
LONGEST_FIRST = (
    "tests/test_docs.py",  # 37
    "tests/codegen/test_package.py",  # 30
    "tests/test_compiled.py",  # 21
    "tests/studies/test_paper.py",  # 20
    "tests/modeling/test_kic_independent.py",  # 20
    "tests/integration/test_same_bytes.py",  # 15
    "tests/cli/test_cli.py",  # 15
    "tests/optimize/test_posture_optimizer.py",  # 13
)


def pytest_collection_modifyitems(session, config, items):
    rank = {path: i for i, path in enumerate(LONGEST_FIRST)}

    def key(item):
        rel = Path(str(item.fspath)).resolve().relative_to(ROOT).as_posix() if str(item.fspath).startswith(str(ROOT)) else ""
        return rank.get(rel, len(rank))

    items.sort(key=key)  # stable: the order inside a file and among the others is kept
