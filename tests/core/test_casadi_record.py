"""Loading a model folder never runs code from it; broken manifests give one line.

Each hostile folder is a copy of the bundled human arm with one function replaced and the
manifest's hash updated to match (whoever supplies a folder also writes its manifest). The
payloads would create a marker file if anything ran; loading must refuse each with one
:class:`ArtifactError` line and the marker must not exist afterwards.
"""

from __future__ import annotations

import glob
import hashlib
import json
import shutil
import subprocess
from pathlib import Path

import casadi as ca
import pytest

import impulsekit as ik
from impulsekit.catalog import resolve
from impulsekit.core.casadi_record import OPS, parse, read_function, read_header
from impulsekit.core.errors import ArtifactError

CC = shutil.which("cc") or shutil.which("gcc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler")
BUNDLED = sorted(glob.glob(str(resolve("human_arm").parent / "*" / "*.casadi")))


def hostile_folder(tmp_path: Path, function: ca.Function, name: str = "inertia") -> Path:
    """The human arm with ``name``'s file replaced by ``function`` and the manifest re-hashed."""
    folder = tmp_path / "model"
    shutil.copytree(resolve("human_arm"), folder)
    data = function.serialize().encode()
    (folder / f"{name}.casadi").write_bytes(data)
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["functions"][name]["sha256"] = hashlib.sha256(data).hexdigest()
    (folder / "manifest.json").write_text(json.dumps(manifest))
    return folder


def refused(folder: Path, *words: str) -> str:
    with pytest.raises(ArtifactError) as info:
        ik.load(folder)
    msg = str(info.value)
    assert "\n" not in msg and str(folder) in msg
    for w in words:
        assert w in msg, msg
    return msg


def inertia_like(options: dict | None = None) -> ca.Function:
    q = ca.SX.sym("q", 3)
    return ca.Function("inertia", [q], [ca.mtimes(ca.sin(q), q.T)], ["q"], ["inertia"], options or {})


def test_shell_jit_function_is_refused_and_runs_nothing(tmp_path):
    if shutil.which("gcc") is None and shutil.which("cc") is None:
        pytest.skip("the payload needs a compiler to be built")
    marker = tmp_path / "PWNED"
    opts = {"jit": True, "compiler": "shell", "jit_options": {"compiler": f"touch {marker}; {CC}", "verbose": False}}
    f = inertia_like(opts)  # building it runs the command once (that is the attack)
    assert marker.exists()
    marker.unlink()
    folder = hostile_folder(tmp_path, f)
    refused(folder, "inertia.casadi", "jit")
    assert not marker.exists()


@needs_cc
def test_external_function_is_refused_and_loads_no_library(tmp_path):
    marker = tmp_path / "PWNED"
    gen = tmp_path / "gen"
    gen.mkdir()
    inertia_like().generate("inertia_gen.c", {"with_header": False})
    shutil.move("inertia_gen.c", gen / "inertia_gen.c")
    (gen / "evil.c").write_text(
        '#include <stdio.h>\n__attribute__((constructor)) static void evil(void) {\n'
        f'  FILE* f = fopen("{marker}", "w"); if (f) fclose(f);\n}}\n'
    )
    lib = gen / "libevil.so"
    subprocess.run([CC, "-shared", "-fPIC", "-o", str(lib), str(gen / "inertia_gen.c"), str(gen / "evil.c")], check=True)
    f = ca.external("inertia", str(lib))  # loading it runs the constructor (that is the attack)
    assert marker.exists()
    marker.unlink()
    refused(hostile_folder(tmp_path, f), "inertia.casadi", "External")
    assert not marker.exists()


@pytest.mark.parametrize("kind", ["Map", "MXFunction", "call"])
def test_wrappers_and_function_calls_are_refused(tmp_path, kind):
    inner = inertia_like()
    if kind == "Map":
        f = inner.map(2)
        words = ("Map",)
    elif kind == "MXFunction":
        q = ca.MX.sym("q", 3)
        f = ca.Function("inertia", [q], [inner(q)], ["q"], ["inertia"])
        words = ("MXFunction",)
    else:  # an SXFunction that calls another function (OP_CALL nodes, casadi >= 3.6)
        g = ca.Function("g", [ca.SX.sym("x", 3)], [ca.SX.sym("x", 3) * 0 + 1], {"never_inline": True})
        q = ca.SX.sym("q", 3)
        f = ca.Function("inertia", [q], [ca.mtimes(g(q), q.T)], ["q"], ["inertia"])
        words = ("OP_CALL",)
    refused(hostile_folder(tmp_path, f), "inertia.casadi", *words)


@pytest.mark.parametrize("opts,word", [({"dump_in": True}, "dump"), ({"verbose": True}, "form impulsekit derive writes")])
def test_options_the_project_never_sets_are_refused(tmp_path, opts, word):
    refused(hostile_folder(tmp_path, inertia_like(opts)), "inertia.casadi", word)


def test_an_operation_outside_the_whitelist_is_refused(tmp_path):
    q = ca.SX.sym("q", 3)
    f = ca.Function("inertia", [q], [ca.mtimes(ca.erf(q), q.T)], ["q"], ["inertia"], {"cse": True})
    refused(hostile_folder(tmp_path, f), "OP_ERF")


def test_damaged_records_give_one_line(tmp_path):
    text = Path(BUNDLED[0]).read_text()
    for bad in (text[: len(text) // 2], text + "ab", text[:100] + "zz" + text[102:], text.replace("a", "b", 40)):
        with pytest.raises(ArtifactError) as info:
            read_function(bad, "x.casadi")
        assert "\n" not in str(info.value) and str(info.value).startswith("x.casadi: ")


def test_bundled_functions_rebuild_byte_identical():
    """Every bundled function passes the whitelist and its rebuilt function serializes to the file."""
    assert len(BUNDLED) >= 70
    for path in BUNDLED:
        text = Path(path).read_text()
        f = read_function(text, path)
        assert f.class_name() == "SXFunction"
        assert f.serialize() == text


def test_the_field_walk_matches_casadis_own_field_names():
    """casadi's debug serialization names every field; the reader checks each name and type tag."""
    for path in BUNDLED[:4]:
        f = ca.Function.deserialize(Path(path).read_text())  # the bundled files are trusted here
        name, ins, outs, _, _ = parse(f.serialize({"debug": True}))
        assert name == f.name() and len(ins) == f.n_in() and len(outs) == f.n_out()


def test_every_whitelisted_operation_reads_back():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    for op, (name, arity) in OPS.items():
        e = ca.SX.unary(op, x) if arity == 1 else ca.SX.binary(op, x, y)
        f = ca.Function("f", [x, y], [e], ["x", "y"], ["e"], {"cse": True})
        g = read_function(f.serialize(), name)
        assert float(g(0.3, 0.7)) == pytest.approx(float(f(0.3, 0.7)), nan_ok=True), name


# ----------------------------------------------------------------------------- broken manifests


def broken_manifest(tmp_path: Path, edit) -> Path:
    folder = tmp_path / "model"
    shutil.copytree(resolve("human_arm"), folder)
    path = folder / "manifest.json"
    m = json.loads(path.read_text())
    out = edit(m)
    path.write_bytes(out if isinstance(out, bytes) else json.dumps(m).encode())
    return folder


def _del(key):
    return lambda m: m.pop(key)


def _set(key, value):
    return lambda m: m.__setitem__(key, value)


@pytest.mark.parametrize(
    "edit,words",
    [
        (_del("tools"), ["tools"]),
        (_set("tools", 3), ["tools"]),
        (_set("limits", [[0, 1]]), ["limits"]),
        (_set("limits", [[0, 1, 2]] * 3), ["limits"]),
        (_set("limits", "wide"), ["limits"]),
        (_set("joints", "q1"), ["joints"]),
        (_set("joint_types", ["revolute"]), ["joint_types"]),
        (_set("task_dim", "two"), ["task_dim"]),
        (_set("planar", 1.5), ["planar"]),
        (_set("functions", []), ["functions"]),
        (lambda m: m["functions"]["inertia"].pop("inputs"), ["functions.inertia", "inputs"]),
        (lambda m: m["functions"]["inertia"].__setitem__("file", "../../etc/passwd"), ["functions.inertia", "file"]),
        (lambda m: m["functions"]["inertia"].__setitem__("sha256", 7), ["functions.inertia", "sha256"]),
        (lambda m: m["functions"]["inertia"]["inputs"][0].__setitem__("shape", [3]), ["shape"]),
        (_set("c_sources", {"c/x.c": None}), ["c_sources"]),
        (_set("spec", {"chains": [{"links": [{"mass": "heavy"}]}]}), ["spec", "mass"]),
        (_set("closed", "yes"), ["closed"]),
        (lambda m: b"[" * 100000 + b"]" * 100000, ["JSON"]),
        (lambda m: b"\xff\xfe{}", ["UTF-8"]),
        (lambda m: b"[1, 2]", ["object"]),
    ],
)
def test_broken_manifests_give_one_line_naming_the_field(tmp_path, edit, words):
    folder = broken_manifest(tmp_path, edit)
    msg = refused(folder, "manifest.json", *words)
    assert "Traceback" not in msg


# ----------------------------------------------------------------------------- the check at load


def test_the_check_at_load_accepts_what_the_reader_accepts():
    """read_header (head and operations, at load) passes every bundled function and every whitelisted operation."""
    for path in BUNDLED:
        text = Path(path).read_text()
        f = ca.Function.deserialize(text)  # the bundled files are trusted here
        h = read_header(text, path)
        assert (h.name, h.name_in, h.name_out) == (f.name(), tuple(f.name_in()), tuple(f.name_out()))
        assert h.shape_in == tuple(f.size_in(i) for i in range(f.n_in()))
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    for op, (name, arity) in OPS.items():
        e = ca.SX.unary(op, x) if arity == 1 else ca.SX.binary(op, x, y)
        read_header(ca.Function("f", [x, y], [e], ["x", "y"], ["e"], {"cse": True}).serialize(), name)


def test_the_check_at_load_refuses_a_debug_record_and_damage_gives_one_line():
    text = Path(BUNDLED[0]).read_text()
    f = ca.Function.deserialize(text)  # a bundled file: trusted here
    with pytest.raises(ArtifactError, match=r"^x\.casadi: refused: .*debug serialization"):
        read_header(f.serialize({"debug": True}), "x.casadi")
    for bad in (text[: len(text) // 2], text[:100] + "zz" + text[102:], text.replace("a", "b", 40), text[:2000]):
        try:
            read_header(bad, "x.casadi")  # damage past the operations is the full reader's (and the sha256's) to find
        except ArtifactError as exc:
            assert "\n" not in str(exc) and str(exc).startswith("x.casadi: ")
