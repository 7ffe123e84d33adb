"""derive writes the same bytes on every machine: not stale, the same under every OpenBLAS kernel, no paths.

The bundled models (``generated/``) are derived once per CPU kernel that OpenBLAS can be made
to run here (``OPENBLAS_CORETYPE``), each in one subprocess deriving every model, and every
file must equal the committed one byte for byte (a tolerance would hide real staleness). A
spatial URDF with tilted joints, rotated inertial frames and lumped fixed links
(``tests/data/portability/spatial_arm.urdf``) must give the same bytes under every kernel
too. ``IMPULSEKIT_REQUIRE_KERNELS=1`` (set by ``.ci/run``) makes a numpy without OpenBLAS (nothing
to force) a failure, so that CI cannot pass without the check; a kernel the CPU cannot run is
skipped (and listed by ``-ra``).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SPECS = ROOT / "modeling" / "specs"
BUNDLED = sorted(p.stem for p in SPECS.glob("*.toml"))
URDF = ROOT / "tests" / "data" / "portability" / "spatial_arm.urdf"
KERNELS = ("Prescott", "Sandybridge", "Haswell", "Zen", "SkylakeX")
REQUIRE = os.environ.get("IMPULSEKIT_REQUIRE_KERNELS") == "1"

# The OpenBLAS kernel a process actually runs (the last line it prints), as threadpoolctl reports it.
_REPORT_KERNEL = """
import json, numpy
from threadpoolctl import threadpool_info
print(json.dumps([i.get("architecture") for i in threadpool_info() if i.get("internal_api") == "openblas"]))
"""

# Derives every job in one process (the import is most of a derive's time), then reports the kernel.
_SCRIPT = """
import json, sys
from impulsekit.cli import main
out, jobs = sys.argv[1], json.loads(sys.argv[2])
for name, args in jobs:
    rc = main(["derive", *args, "--out", out + "/" + name, "--quiet"])
    if rc:
        sys.exit(rc)
""" + _REPORT_KERNEL


def _jobs(urdf: Path = URDF) -> list:
    return [[n, [str(SPECS / f"{n}.toml")]] for n in BUNDLED] + [["spatial_arm", [str(urdf), "--tip", "tip"]]]


def _env(kernel: str | None, **extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")}
    if kernel:
        env["OPENBLAS_CORETYPE"] = kernel
    env.update(extra)
    return env


def _run(out: Path, kernel: str | None, jobs: list, cwd: Path = ROOT, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", _SCRIPT, str(out), json.dumps(jobs)], capture_output=True, text=True,
                          cwd=cwd, env=_env(kernel, **env))


def _files(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def _arch(proc: subprocess.CompletedProcess) -> str | None:
    names = json.loads(proc.stdout.strip().splitlines()[-1]) if proc.stdout.strip() else []
    return names[0] if names else None


def _probe(kernel: str | None) -> str | None:
    """The kernel OpenBLAS runs with ``OPENBLAS_CORETYPE=kernel`` (None: as autodetected), or None if the process fails."""
    proc = subprocess.run([sys.executable, "-c", _REPORT_KERNEL], capture_output=True, text=True, env=_env(kernel))
    return _arch(proc) if proc.returncode == 0 else None


@pytest.fixture(scope="module")
def native(tmp_path_factory) -> tuple[Path, str | None]:
    """Every model derived with the machine's own kernel choice (OPENBLAS_CORETYPE as the environment has it)."""
    out = tmp_path_factory.mktemp("native")
    proc = subprocess.run([sys.executable, "-c", _SCRIPT, str(out), json.dumps(_jobs())], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    return out, _arch(proc)


@pytest.fixture(scope="module")
def by_kernel(tmp_path_factory, native):
    """``get(kernel) -> (folder, architecture run)``, or a skip when OpenBLAS cannot run that kernel here; one derive per architecture."""
    auto = None
    done: dict[str, tuple[Path, str]] = {native[1]: native} if native[1] else {}  # the native run is one of them

    def get(kernel: str):
        nonlocal auto
        if auto is None:
            auto = _probe(None) or ""
            if not auto:
                (pytest.fail if REQUIRE else pytest.skip)("numpy does not run on OpenBLAS here: no kernel to force")
        arch = _probe(kernel)
        # a kernel the CPU cannot run either crashes (a signal) or falls back to the autodetected one
        if arch is None or (arch.lower() == auto.lower() and kernel.lower() != auto.lower()):
            pytest.skip(f"OpenBLAS cannot run the {kernel} kernel on this CPU (it ran {arch or 'nothing'})")
        if arch not in done:
            out = tmp_path_factory.mktemp(f"kernel_{arch}")
            proc = _run(out, kernel, _jobs())
            assert proc.returncode == 0, proc.stderr
            assert _arch(proc) == arch
            done[arch] = (out, arch)
        return done[arch]

    return get


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_artifacts_are_not_stale(name, native):
    fresh = native[0] / name
    committed = ROOT / "generated" / name
    cmd = f"impulsekit derive modeling/specs/{name}.toml --out generated/{name}"
    assert committed.is_dir(), f"generated/{name} is missing; regenerate with: {cmd}"
    a, b = _files(fresh), _files(committed)
    stale = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    assert not stale, f"generated/{name} is stale ({', '.join(stale)} differ); regenerate with: {cmd}"


@pytest.mark.parametrize("kernel", KERNELS)
def test_every_openblas_kernel_derives_the_committed_bytes(kernel, by_kernel, native):
    out, arch = by_kernel(kernel)
    for name in BUNDLED:
        a, b = _files(out / name), _files(ROOT / "generated" / name)
        differ = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
        assert not differ, f"{name} under OPENBLAS_CORETYPE={kernel} (ran {arch}): {', '.join(differ)} differ from generated/{name}"
    a, b = _files(out / "spatial_arm"), _files(native[0] / "spatial_arm")
    differ = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    assert not differ, f"spatial_arm.urdf under OPENBLAS_CORETYPE={kernel} (ran {arch}): {', '.join(differ)} differ from the native derive"


def test_no_path_reaches_an_artifact(tmp_path, native):
    # the same spec from other folders, other working directories, HOME and TMPDIR: the same bytes
    here = tmp_path / "elsewhere" / "deeper"
    (here / "specs").mkdir(parents=True)
    shutil.copy(URDF, here / "specs" / "arm.urdf")
    shutil.copy(SPECS / "five_bar.toml", here / "specs" / "five_bar.toml")
    for sub in ("home", "tmp", "work"):
        (here / sub).mkdir()
    jobs = [["five_bar", [str(here / "specs" / "five_bar.toml")]], ["spatial_arm", [str(here / "specs" / "arm.urdf"), "--tip", "tip"]]]
    proc = _run(here / "out", None, jobs, cwd=here / "work", HOME=str(here / "home"), TMPDIR=str(here / "tmp"))
    assert proc.returncode == 0, proc.stderr
    for name in ("five_bar", "spatial_arm"):
        a, b = _files(here / "out" / name), _files(native[0] / name)
        assert a.keys() == b.keys()
        assert [k for k in a if a[k] != b[k]] == [], name
        blob = b"".join(a.values())
        for p in (str(here), str(tmp_path), str(ROOT)):
            assert p.encode() not in blob, f"{name}: the path {p} is in an artifact"
