"""Model text reaches generated C only through :mod:`impulsekit.codegen.escape`.

The escaping functions against comment terminators, newlines, backslashes, trigraphs, NULs and
non-ASCII text, compiled by gcc; a model folder whose manifest carries C in a description, a unit
or a joint name builds with ``compiled=True`` and runs nothing; random text in every manifest
string that reaches C renders C whose code (comments and string contents aside) is unchanged.
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import impulsekit as ik
from impulsekit.codegen.escape import c_comment_text, c_identifier, c_string_literal
from impulsekit.codegen.package import render
from impulsekit.codegen.plan import check_prefix, plan_export
from impulsekit.compiled import cache_key
from impulsekit.core.artifact import load_artifact
from impulsekit.core.errors import ExportError, ImpulsekitError

ROOT = Path(__file__).resolve().parents[2]
GCC = shutil.which("gcc") or shutil.which("cc")
STRICT = ["-std=c99", "-Werror", "-Wall", "-Wextra", "-pedantic", "-Wtrigraphs", "-Wcomment"]
needs_cc = pytest.mark.skipif(GCC is None, reason="no C compiler")

TRIGRAPHS = ["??=", "??(", "??/", "??)", "??'", "??<", "??!", "??>", "??-"]
NASTY = [
    "",
    "plain joint",
    "arm/shoulder",
    "*/",
    "/*",
    "*/ int x; /*",
    "*\\\n/ int x; /\\\n*",  # a comment closed and reopened across backslash-newline splices
    "line\nbreak",
    "carriage\rreturn",
    "\r\n",
    "back\\slash",
    "ends in backslash\\",
    "\\",
    '"quoted"',
    '\\"',
    "*", "/", "?", "**//", "*/*/", "/**/",
    *TRIGRAPHS,
    "".join(TRIGRAPHS),
    "???/",
    "??/\n",
    "*??/\n/",
    "tab\there",
    "\x01\x1b[31m\x7f",
    "100%d %s %n",
    "caf\u00e9 \u2028 \u00ff \U0001f600",
    "#define X 1",
    "\f\v",
]
PAYLOAD = '*/int system();__attribute__((constructor))static void p(void){system("id>PWNED");}/*'


def compile_ok(tmp_path: Path, source: str, *extra: str, name: str = "t.c") -> subprocess.CompletedProcess:
    path = tmp_path / name
    path.write_bytes(source.encode("ascii"))
    return subprocess.run([GCC, *STRICT, *extra, str(path)], capture_output=True, text=True, cwd=tmp_path)


# ----------------------------------------------------------------------------- the escaping functions


def test_comment_text_is_printable_ascii_without_comment_or_trigraph_pairs():
    for s in NASTY:
        out = c_comment_text(s)
        assert out.isascii() and all(0x20 <= ord(c) < 0x7F for c in out), (s, out)
        assert "*/" not in out and "/*" not in out and "??" not in out, (s, out)
        assert out[:1] not in ("*", "/", "?") and out[-1:] not in ("*", "/", "?", "\\"), (s, out)
    assert c_comment_text("arm/shoulder") == "arm/shoulder"
    assert c_comment_text("a\nb\\c\0") == "a\\x0ab\\x5cc\\x00"


@needs_cc
def test_comment_text_compiles_inside_block_and_line_comments(tmp_path):
    """Each escaped text in a block comment and a line comment, between code lines that must all survive."""
    lines = []
    for i, s in enumerate(NASTY):
        t = c_comment_text(s)
        lines += [f"/* {t} */", f"static const int k{i}a = {i};", f"/* {t}", f" * {t} */", f"static const int k{i}b = {i};",
                  f"// {t}", f"static const int k{i}c = {i};"]  # fmt: skip
    total = " + ".join(f"k{i}a + k{i}b + k{i}c" for i in range(len(NASTY)))
    lines += [f"int main(void) {{ return ({total}) == {3 * sum(range(len(NASTY)))} ? 0 : 1; }}", ""]
    proc = compile_ok(tmp_path, "\n".join(lines), "-o", str(tmp_path / "t"))
    assert proc.returncode == 0, proc.stderr
    assert subprocess.run([str(tmp_path / "t")]).returncode == 0


@needs_cc
def test_string_literal_compiles_and_round_trips(tmp_path):
    """The literal's value is the text's UTF-8 bytes, byte for byte, as the compiled program sees them."""
    texts = [s for s in NASTY if "\0" not in s] + ["x" * 4095]
    decls = [f"static const char s{i}[] = {c_string_literal(s)};" for i, s in enumerate(texts)]
    prints = [f'  dump(s{i}, sizeof s{i} - 1);' for i in range(len(texts))]
    source = "\n".join([
        "#include <stdio.h>",
        *decls,
        "static void dump(const char *s, size_t n) {",
        "  size_t i;",
        "  for (i = 0; i < n; ++i) printf(\"%02x\", (unsigned)(unsigned char)s[i]);",
        "  printf(\"\\n\");",
        "}",
        "int main(void) {",
        *prints,
        "  return 0;",
        "}",
        "",
    ])  # fmt: skip
    proc = compile_ok(tmp_path, source, "-o", str(tmp_path / "t"))
    assert proc.returncode == 0, proc.stderr
    out = subprocess.run([str(tmp_path / "t")], capture_output=True, text=True, check=True).stdout.split("\n")
    assert out[: len(texts)] == [s.encode("utf-8").hex() for s in texts]
    for s in texts:
        lit = c_string_literal(s)
        assert lit.startswith('"') and lit.endswith('"') and lit.isascii() and "\n" not in lit and "??" not in lit


@pytest.mark.parametrize("text", ["a\0b", "\0", "\ud800 lone surrogate", "x" * 4096, 3, None])
def test_string_literal_refuses_what_no_c_string_holds_in_one_line(text):
    with pytest.raises(ExportError, match=r"^joints\[0\]: expected") as exc:
        c_string_literal(text, "joints[0]")
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("good", ["a", "human_arm", "A9_z", "impulse"])
def test_identifier_accepts_c_identifiers(good):
    assert c_identifier(good, "f") == good


@pytest.mark.parametrize("bad", ["", "9a", "_a", "a\n", "a-b", "a b", "int", "static", "caf\u00e9", "a*/", "a/*", "a\0", 7, None, "a.c", "../x"])
def test_identifier_refuses_anything_else_naming_the_field_in_one_line(bad):
    with pytest.raises(ExportError, match=r"^model\.json: functions\.x: expected a C identifier") as exc:
        c_identifier(bad, "model.json: functions.x")
    assert "\n" not in str(exc.value)


def test_prefix_with_a_trailing_newline_is_refused():
    """``$`` in a regex matches before a final newline: the prefix (a file name) is matched whole."""
    with pytest.raises(ExportError, match="--prefix: expected a C identifier"):
        check_prefix("human_arm\n")


# ----------------------------------------------------------------------------- a hostile model folder, compiled


def _hostile_copy(tmp_path: Path, edit) -> Path:
    """generated/human_arm with two functions only (a quick compile), its manifest edited by ``edit``."""
    folder = tmp_path / "model"
    shutil.copytree(ROOT / "generated" / "human_arm", folder)
    mf = folder / "manifest.json"
    m = json.loads(mf.read_text())
    m["functions"] = {k: v for k, v in m["functions"].items() if k in ("impulse", "gravity")}
    edit(m)
    mf.write_text(json.dumps(m))
    return folder


def _set_joint(m: dict, i: int, name: str) -> None:
    old = m["joints"][i]
    m["joints"][i] = name
    m["independent"] = [name if j == old else j for j in m.get("independent", m["joints"])]


JOINT_PAYLOAD = 'j*\\\n/\nint system(const char *);\n__attribute__((constructor)) static void p(void){system("id>PWNED");}\n/\\\n*'
CASES = {
    "description": lambda m: m["functions"]["impulse"].__setitem__("description", PAYLOAD),
    "unit": lambda m: m["functions"]["impulse"]["inputs"][0].__setitem__("unit", PAYLOAD),
    "joint": lambda m: _set_joint(m, 0, JOINT_PAYLOAD),
    "joint_type": lambda m: m["joint_types"].__setitem__(0, PAYLOAD),
    "tool": lambda m: m["tools"].__setitem__("casadi", "3.8.2\n" + PAYLOAD),
}


@needs_cc
@pytest.mark.parametrize("field", list(CASES))
def test_manifest_text_builds_as_text_and_runs_nothing(tmp_path, monkeypatch, field):
    """The issue's exploit: C in a manifest string gave a constructor that ran at build/load. Now it is comment text."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("IMPULSEKIT_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("CC", raising=False)
    folder = _hostile_copy(tmp_path, CASES[field])
    m = ik.load(folder, compiled=True)
    assert m.compiled
    assert not list(tmp_path.rglob("PWNED")), "the manifest's C ran"
    q = [0.3, 0.4, 0.5]
    assert m.impulse(q, (1, 0), 0.6) == pytest.approx(ik.load("human_arm").impulse(q, (1, 0), 0.6), rel=1e-12)
    (lib,) = (tmp_path / "cache").rglob("lib*_runtime.so")
    so = ctypes.CDLL(str(lib))
    so.human_arm_joint_name.restype = ctypes.c_char_p
    want = json.loads((folder / "manifest.json").read_text())["joints"][0]
    assert so.human_arm_joint_name(0).decode("utf-8") == want  # a joint name, newline and all, is data
    assert not list(tmp_path.rglob("PWNED"))


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda m: m.__setitem__("spec_sha256", 'x"\n' + PAYLOAD), r"spec_sha256: expected 64 lowercase hexadecimal digits"),
        (lambda m: _set_joint(m, 1, "nul\0joint"), r"joints\[1\]: expected text without NUL"),
        (lambda m: m["functions"]["impulse"]["outputs"][0].__setitem__("unit", "N\0s"), r"functions\.impulse\.impulse\.unit: expected text without NUL"),
    ],
)
def test_manifest_text_no_c_can_hold_is_refused_in_one_line(tmp_path, monkeypatch, edit, message):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("IMPULSEKIT_CACHE", str(tmp_path / "cache"))
    folder = _hostile_copy(tmp_path, edit)
    with pytest.raises(ExportError, match=message) as exc:
        ik.load(folder, compiled=True)
    assert "\n" not in str(exc.value)
    assert not list(tmp_path.rglob("PWNED")) and not (tmp_path / "cache").exists()


def test_cache_key_covers_every_byte_of_the_c():
    files = {"a.h": "/* x */\n", "a.c": '#include "a.h"\n'}
    key, ident = cache_key(files, ["cc"], "cc 1")
    assert set(ident["sources"]) == set(files)
    for name in files:
        for i in range(len(files[name])):
            changed = dict(files)
            changed[name] = files[name][:i] + chr(ord(files[name][i]) ^ 1) + files[name][i + 1 :]
            assert cache_key(changed, ["cc"], "cc 1")[0] != key, (name, i)
    assert cache_key({**files, "b.c": ""}, ["cc"], "cc 1")[0] != key


# ----------------------------------------------------------------------------- random text in every manifest string that reaches C


@pytest.fixture(scope="module")
def small_artifact():
    art = load_artifact(ROOT / "generated" / "human_arm")
    return dataclasses.replace(art, functions={"impulse": art.functions["impulse"]})


TEXT = st.lists(st.one_of(st.characters(), st.sampled_from([*"*/?\\\"'\n\r\t\0#%", "*\\\n/", *TRIGRAPHS])), max_size=10).map("".join)
_STRING = re.compile(r'"(?:[^"\\\n]|\\.)*"')


def _code(folder: Path, name: str) -> str:
    """What the compiler sees of a file: preprocessed by gcc (comments gone, splices and trigraphs applied), strings blanked."""
    proc = subprocess.run([GCC, "-std=c99", "-E", "-P", name], capture_output=True, text=True, cwd=folder)
    assert proc.returncode == 0, proc.stderr
    return _STRING.sub('""', proc.stdout)


def _write(folder: Path, files: dict[str, str]) -> Path:
    folder.mkdir()
    for fname, text in files.items():
        (folder / fname).write_text(text)
    return folder


@pytest.fixture(scope="module")
def neutral_code(small_artifact, tmp_path_factory):
    """The small model's C with its own (harmless) text, as the compiler sees it."""
    folder = _write(tmp_path_factory.mktemp("neutral") / "c", render(plan_export(small_artifact, origin="derive")))
    return {f: _code(folder, f) for f in ("human_arm.h", "human_arm.c", "example.c")}


@needs_cc
@settings(max_examples=15, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(desc=TEXT, unit=TEXT, joint=TEXT, joint_type=TEXT, tool=TEXT)
def test_random_manifest_text_is_refused_or_only_text(small_artifact, neutral_code, tmp_path_factory, desc, unit, joint, joint_type, tool):
    """Random text (controls, NUL, trigraphs, comment marks, non-ASCII) in every manifest string that reaches C:
    a one-line ExportError, or C that compiles strictly, whose code is the harmless model's (only comments
    and string contents differ) and whose joint name is the text, byte for byte."""
    art = dataclasses.replace(
        small_artifact,
        descriptions={"impulse": desc},
        units={"impulse": {**small_artifact.units["impulse"], "q": unit, "impulse": unit}},
        joints=(joint, *small_artifact.joints[1:]),
        independent=(joint, *small_artifact.independent[1:]),
        joint_types=(joint_type, *small_artifact.joint_types[1:]),
        tools={**small_artifact.tools, "casadi": tool},
    )
    try:
        files = render(plan_export(art, origin="derive"))
    except ImpulsekitError as exc:
        assert isinstance(exc, ExportError) and "\n" not in str(exc)
        assert "\0" in joint + unit, exc  # the only text no C string can hold
        return
    folder = _write(tmp_path_factory.mktemp("random") / "c", files)
    for f, code in neutral_code.items():
        assert _code(folder, f) == code, f"{f}: the manifest's text changed the code"
    (folder / "lit.c").write_text('#include <stdio.h>\n#include "human_arm.h"\n'
                                  "int main(void) { fputs(human_arm_joint_name(0), stdout); return 0; }\n")  # fmt: skip
    cmd = [GCC, *STRICT, "-o", "lit", "lit.c", "human_arm.c", "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=folder)
    assert proc.returncode == 0, proc.stderr
    assert subprocess.run([str(folder / "lit")], capture_output=True, check=True).stdout == joint.encode("utf-8")
    assert sorted(p.name for p in folder.iterdir()) == sorted([*files, "lit.c", "lit"])  # nothing else was made
