"""The installed layout: one top-level package, ``impulsekit``, that a user's own folders
named ``runtime``, ``modeling`` or ``generated`` can neither shadow nor be shadowed by."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.packaging.layers import FOLDERS, ROOT


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> zipfile.ZipFile:
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(ROOT)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    (whl,) = out.glob("impulsekit-*.whl")
    return zipfile.ZipFile(whl)


def test_the_wheel_holds_one_top_level_package(wheel):
    names = wheel.namelist()
    top = sorted({n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))})
    assert top == ["impulsekit"]
    (tl,) = [n for n in names if n.endswith(".dist-info/top_level.txt")] or [None]
    if tl:
        assert wheel.read(tl).decode().split() == ["impulsekit"]


def test_every_source_file_and_artifact_is_in_the_wheel(wheel):
    names = set(wheel.namelist())
    want = []
    for folder, package in FOLDERS.items():
        base = package.replace(".", "/")
        for path in sorted((ROOT / folder).rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts and path.suffix not in (".pyc",):
                want.append(f"{base}/{path.relative_to(ROOT / folder).as_posix()}")
    missing = [w for w in want if w not in names]
    assert not missing, f"{len(missing)} files of the source tree are not in the wheel, e.g. {missing[:5]}"
    # the bundled artifacts and their C sources by name, so an empty glob cannot pass
    for model in ("human_arm", "testbed", "dual_arm", "five_bar", "rrr3"):
        assert f"impulsekit/generated/{model}/manifest.json" in names
        assert f"impulsekit/generated/{model}/impulse.casadi" in names
        assert f"impulsekit/generated/{model}/c/{model}.c" in names and f"impulsekit/generated/{model}/c/{model}.h" in names
    assert "impulsekit/modeling/specs/human_arm.toml" in names


def _run(code: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd)


def test_users_own_runtime_modeling_and_generated_do_not_shadow_impulsekit(tmp_path):
    for pkg in ("runtime", "modeling", "generated"):
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text(f"OWNER = 'user {pkg}'\n")
    # a protobuf-like generated/ package with a folder that is not a model
    (tmp_path / "generated" / "human_arm").mkdir()
    (tmp_path / "generated" / "human_arm" / "messages_pb2.py").write_text("")
    code = (
        "import impulsekit, runtime, modeling, generated\n"
        "m = impulsekit.load('human_arm')\n"
        "from impulsekit.catalog import bundled_dir\n"
        "assert m.path.resolve() == (bundled_dir() / 'human_arm').resolve(), m.path\n"
        "assert abs(m.impulse([0.3, 1.2, 0.0], (1, 0), 0.6, 0.35) - 0.12244396659650447) < 1e-12\n"
        "print(runtime.OWNER, modeling.OWNER, generated.OWNER, sep=',')\n"
    )
    proc = _run(code, tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "user runtime,user modeling,user generated"


@pytest.mark.parametrize("folder", sorted(FOLDERS))
def test_the_repository_folders_cannot_be_imported_under_their_bare_names(folder):
    proc = _run(f"import {folder}", ROOT)
    assert proc.returncode == 1
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("ImportError:") and "import impulsekit" in last, proc.stderr
