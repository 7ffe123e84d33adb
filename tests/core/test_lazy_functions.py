"""A model folder's functions: every file verified at load, each function built on its first use.

:func:`impulsekit.core.artifact.load_functions` checks every file's sha256 and its record's
head and operations when the model is loaded (the refusals of ``test_casadi_record.py`` and
``test_manifest_checks.py`` stay there) and builds a function from the very bytes it hashed
when it is first looked up, once, whichever thread asks first. The values are those of
casadi's own deserializer of the same (trusted, bundled) file, bit for bit.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import threading
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import impulsekit as ik
import impulsekit.core.artifact as artifact
from impulsekit.core.artifact import load_functions, read_manifest
from impulsekit.core.errors import ArtifactError

ROOT = Path(__file__).resolve().parents[2]
BUNDLED = sorted(p.name for p in (ROOT / "generated").iterdir() if (p / "manifest.json").is_file())


@pytest.fixture()
def arm(tmp_path) -> Path:
    dst = tmp_path / "human_arm"
    shutil.copytree(ROOT / "generated" / "human_arm", dst)
    return dst


@pytest.fixture()
def reads(monkeypatch) -> list[str]:
    """The files whose graph is read (``read_function``), in order; the process-wide cache emptied first."""
    seen: list[str] = []
    real = artifact.read_function

    def counting(text, source):
        seen.append(Path(source).stem)
        return real(text, source)

    monkeypatch.setattr(artifact, "_FUNCTIONS", {})
    monkeypatch.setattr(artifact, "read_function", counting)
    return seen


def test_a_load_builds_no_function_and_a_call_builds_its_own(arm, reads):
    m = ik.load(arm)
    assert reads == [] and m._functions.loaded() == []
    assert len(m.function_names) == len(json.loads((arm / "manifest.json").read_text())["functions"])
    m.impulse([0.2, 1.0, 0.1], (1, 0), 0.6)
    assert reads == ["impulse"]
    m.inertia([0.2, 1.0, 0.1])
    m.inertia([0.3, 1.0, 0.1])
    assert reads == ["impulse", "inertia"] and m._functions.loaded() == ["impulse", "inertia"]


def test_concurrent_first_lookups_build_the_function_once(arm, reads):
    functions = load_functions(arm, read_manifest(arm))
    start = threading.Barrier(6)
    got: list = []

    def ask():
        start.wait()
        got.append(functions["inertia_power"])

    threads = [threading.Thread(target=ask) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert reads == ["inertia_power"] and len(got) == 6 and all(f is got[0] for f in got)


def test_a_function_is_built_from_the_bytes_hashed_at_load(arm, reads):
    """The file replaced after the load: the function is still the one verified (never re-read from disk)."""
    m = ik.load(arm)
    q = [0.2, 1.0, 0.1]
    (arm / "inertia.casadi").write_text((arm / "gravity.casadi").read_text())
    assert m.function("inertia").name() == "inertia"
    assert np.array_equal(m.inertia(q), ik.load(ROOT / "generated" / "human_arm").inertia(q))


def test_a_file_changed_after_the_manifest_was_read_is_refused(arm):
    """Between read_manifest and load_functions another function of the same signature is put in place."""
    manifest = read_manifest(arm)
    q = ca.SX.sym("q", 3)
    other = ca.Function("inertia", [q], [ca.mtimes(ca.sin(q), ca.cos(q).T)], ["q"], ["inertia"], {"cse": True})
    (arm / "inertia.casadi").write_text(other.serialize())
    with pytest.raises(ArtifactError, match=r"inertia\.casadi: sha256: expected .* from the manifest") as info:
        load_functions(arm, manifest)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("name", BUNDLED)
def test_every_function_gives_the_numbers_of_casadis_own_deserializer(name):
    """Bit for bit, on every bundled model, against ``Function.deserialize`` of the same (trusted) file."""
    folder = ROOT / "generated" / name
    manifest = read_manifest(folder)
    functions = load_functions(folder, manifest)
    rng = np.random.default_rng(29)
    for fname, entry in manifest["functions"].items():
        text = (folder / entry["file"]).read_text()
        assert hashlib.sha256(text.encode()).hexdigest() == entry["sha256"]
        trusted = ca.Function.deserialize(text)
        args = [rng.uniform(-1, 1, size=trusted.size_in(i)) for i in range(trusted.n_in())]
        ours = functions[fname](*args)
        ref = trusted(*args)
        ours, ref = (ours if isinstance(ours, (list, tuple)) else [ours]), (ref if isinstance(ref, (list, tuple)) else [ref])
        for a, b in zip(ours, ref):
            assert np.array_equal(np.array(a), np.array(b), equal_nan=True), (name, fname)
