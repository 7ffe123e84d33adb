"""The C package as a controller ships it: single precision, checked inputs, one step per cycle, bare-metal builds.

``export-c --precision float`` is built for the host: every function stays within the float
tolerance its header states of casadi's virtual machine in double at random postures the export did
not see (the double build equals that virtual machine to 1e-14: ``test_package.py``'s ``RTOL``). ``--checks`` returns each documented code
when its fault is made on purpose and 0 with the unchecked code's results otherwise; its outputs
may alias its inputs, the unchecked code's may not. ``--step`` equals the calls it replaces. With
``arm-none-eabi-gcc`` installed, the float library compiles for Cortex-M4F and M7 under the strict
flags and needs nothing beyond libm (no double emulation on the M4F).
"""

from __future__ import annotations

import ctypes
import json
import os
import re
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from impulsekit.codegen.measure import SEED, random_inputs
from impulsekit.codegen.package import EXPORT_JSON, export_package, render
from impulsekit.codegen.plan import RETURN_CODES, plan_export
from impulsekit.codegen.step import PARTS, with_step
from impulsekit.compiled import model_artifact

ROOT = Path(__file__).resolve().parents[2]
STRICT = ["-O2", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-Wshadow", "-Wconversion", "-Wdouble-promotion", "-fno-math-errno"]
CODES = {name: value for name, value, _ in RETURN_CODES}
CHECKED = ["impulse", "forward_dynamics", "contact_velocity", "cutting_dynamics", "contact_position", "body_positions"]

needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
pytestmark = needs_cc


def start_build(pkg: Path, name: str = "lib.so") -> subprocess.Popen:
    """Start compiling the package's library units (export.json's sources) into one shared library, strict flags."""
    sources = json.loads((pkg / EXPORT_JSON).read_text())["sources"]
    cmd = ["cc", *STRICT, "-fPIC", "-shared", "-o", name, *sources, "-lm"]
    return subprocess.Popen(cmd, cwd=pkg, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish_build(pkg: Path, proc: subprocess.Popen, name: str = "lib.so") -> ctypes.CDLL:
    _, err = proc.communicate()
    assert proc.returncode == 0, err
    return ctypes.CDLL(str(pkg / name))


def build(pkg: Path, name: str = "lib.so") -> ctypes.CDLL:
    return finish_build(pkg, start_build(pkg, name), name)


def entries(pkg: Path) -> dict:
    return json.loads((pkg / EXPORT_JSON).read_text())["functions"]


def call(lib, entry: dict, case: dict, real=ctypes.c_double, checked: bool = False, alias: tuple[str, str] | None = None,
         null_input: str | None = None, null_work: bool = False):  # fmt: skip
    """Call the typed ``<prefix>_<function>``; returns (return code, outputs as float64 arrays).

    ``alias=(output, input)`` passes the input's buffer as that output too.
    """
    dtype = np.float32 if real is ctypes.c_float else np.float64
    fn = getattr(lib, entry["symbol"])
    argtypes, args, buffers = [], [], {}
    for a in entry["inputs"]:
        v = np.array(case[a["name"]], dtype=dtype).reshape(-1)
        if v.size == 1:
            argtypes.append(real)
            args.append(float(v[0]))
        else:
            buffers[a["name"]] = v
            argtypes.append(ctypes.c_void_p)
            args.append(None if a["name"] == null_input else v.ctypes.data)
    outs = {}
    for a in entry["outputs"]:
        if alias and a["name"] == alias[0]:
            outs[a["name"]] = buffers[alias[1]]
        else:
            outs[a["name"]] = np.full(a["shape"][0] * a["shape"][1], 7.0, dtype=dtype)  # a sentinel: "not written"
        argtypes.append(ctypes.c_void_p)
        args.append(outs[a["name"]].ctypes.data)
    work = np.zeros(max(1, entry["work"]), dtype=dtype)
    argtypes.append(ctypes.c_void_p)
    args.append(None if null_work else work.ctypes.data)
    fn.argtypes, fn.restype = argtypes, ctypes.c_int
    rc = fn(*args)
    return rc, {k: v.astype(np.float64) for k, v in outs.items()}


def reference(f: ca.Function, case: dict) -> dict[str, np.ndarray]:
    """casadi's virtual machine in double, outputs flattened column-major."""
    out = f.call({f.name_in(k): ca.DM(case[f.name_in(k)]).reshape(f.size_in(k)) for k in range(f.n_in())})
    return {k: np.array(ca.vec(v).full()).ravel() for k, v in out.items()}


def stated_tolerances(header: str) -> dict[tuple[str, str], tuple[str, float]]:
    """(function, output) -> (relative | absolute, tolerance) as the header's notes state them."""
    out, current = {}, None
    for ln in header.splitlines():
        m = re.match(r" \* \w+: (\w+)$", ln)  # a function's heading: " * human_arm_impulse: impulse"
        if m:
            current = m.group(1)
        m = re.match(r" \* float: (\w+) (relative|absolute)\b.* error \S+, tolerance (\S+) ", ln)
        if m and current:
            out[(current, m.group(1))] = (m.group(2), float(m.group(3)))
    return out


# ----------------------------------------------------------------------------- single precision


FLOAT_FUNCTIONS = ["impulse", "impulse_vector", "internal_impulse", "inertia", "inverse_dynamics", "forward_dynamics", "contact_velocity"]
"""Every kind of function (impulse, its vector, the absolute-error internal moment, dynamics both ways, kinematics):
all 16 would double the test's compile time, and the export measures whichever are exported the same way."""


@pytest.fixture(scope="module")
def precision_pair(tmp_path_factory):
    """The human arm's functions in float (measured at export), built once."""
    art = model_artifact("human_arm")
    fl = export_package(art, tmp_path_factory.mktemp("precision") / "float", precision="float", functions=FLOAT_FUNCTIONS)
    return art, fl, build(fl)


def test_float_package_computes_in_float_only(precision_pair):
    """No double literal, no double libm call, no double in any signature: the M4F never emulates."""
    _, fl, _ = precision_pair
    for path in fl.glob("human_arm*.c"):
        code = "\n".join(ln for ln in path.read_text().splitlines() if not ln.lstrip().startswith(("/*", "*")))
        assert not re.search(r"\bdouble\b", code), path.name
        assert not re.search(r"(?<![\w.])(sin|cos|sqrt|atan2|fabs)\(", code), path.name
        assert not re.search(r"(?<![\w.])\d+\.\d*(e[+-]?\d+)?(?![\w.f])", code), path.name  # every literal has its f
    header = (fl / "human_arm.h").read_text()
    assert "absolute (0 in exact arithmetic)" in header  # the planar internal moment about a revolute axis
    assert "int human_arm_inverse_dynamics(const float *q, const float *qd, const float *qdd, float *tau, float *work);" in header
    assert "-fno-math-errno" in header and "Loses most:" in header


def test_float_within_its_stated_tolerance_of_double(precision_pair):
    """At 40 random cases the export did not see (another seed), every output of every function of the
    float build is within the tolerance its header states of casadi's virtual machine in double."""
    art, fl, flib = precision_pair
    tolerances = stated_tolerances((fl / "human_arm.h").read_text())
    fe = entries(fl)
    assert set(fe) == set(FLOAT_FUNCTIONS) and {f for f, _ in tolerances} == set(fe)
    cases = random_inputs(plan_export(art), None, seed=SEED + 1, count=40)
    cases = [{k: np.float32(v).astype(float).tolist() for k, v in c.items()} for c in cases]  # both see the same inputs
    for name in FLOAT_FUNCTIONS:
        f = art.functions[name]
        wants = [reference(f, c) for c in cases]
        for case, want in zip(cases, wants):
            rc, got = call(flib, fe[name], case, real=ctypes.c_float)
            assert rc == 0
            for out, w in want.items():
                kind, tol = tolerances[(name, out)]
                err = np.max(np.abs(got[out] - w))
                if kind == "relative":  # the export's measure: relative, with a floor at 1e-3 of the median magnitude
                    floor = 1e-3 * np.median([np.max(np.abs(x[out])) for x in wants])
                    err /= max(np.max(np.abs(w)), floor)
                assert err <= tol, (name, out, err, tol)


# ----------------------------------------------------------------------------- checked API and the step


@pytest.fixture(scope="module")
def checked(tmp_path_factory):
    """The human arm's checked package (double) with the step, and its library."""
    pkg = export_package(model_artifact("human_arm"), tmp_path_factory.mktemp("checked") / "c", functions=CHECKED, checks=True, step=True)
    return pkg, build(pkg), entries(pkg)


VALID = {
    "q": [0.3, 1.2, -0.4], "qd": [0.5, -0.3, 0.2], "qdd": [1.0, -2.0, 0.5], "tau": [3.0, -1.0, 0.4], "direction": [1.0, 0.0],
    "speed": [0.6], "restitution": [0.2], "workpiece_inverse_mass": [1 / 0.35], "cutting_force": [12.0],
}  # fmt: skip


@pytest.mark.parametrize("name", CHECKED + ["step"])
def test_valid_inputs_return_0_and_the_unchecked_results(checked, name):
    """Checks change nothing of a valid call: code 0, outputs equal casadi's own entry point bit for bit."""
    pkg, lib, fns = checked
    rc, got = call(lib, fns[name], VALID)
    assert rc == CODES["OK"]
    entry = fns[name]
    ptr = ctypes.POINTER(ctypes.c_double)
    keep = [np.array(VALID[a["name"]], dtype=float) for a in entry["inputs"]]
    args = (ptr * max(1, entry["sz_arg"]))(*[v.ctypes.data_as(ptr) for v in keep])
    raw = {a["name"]: np.zeros(a["shape"][0] * a["shape"][1]) for a in entry["outputs"]}
    res = (ptr * max(1, entry["sz_res"]))(*[v.ctypes.data_as(ptr) for v in raw.values()])
    assert getattr(lib, entry["casadi_symbol"])(args, res, None, None, 0) == 0
    for k in raw:
        np.testing.assert_array_equal(got[k], raw[k])


@pytest.mark.parametrize(
    "change, code",
    [
        ({"null": "q"}, "ERR_NULL"),
        ({"null": "direction"}, "ERR_NULL"),
        ({"q": [float("nan"), 1.2, -0.4]}, "ERR_INPUT"),
        ({"direction": [float("inf"), 0.0]}, "ERR_INPUT"),
        ({"direction": [0.0, 0.0]}, "ERR_INPUT"),
        ({"speed": [-0.1]}, "ERR_INPUT"),
        ({"restitution": [1.5]}, "ERR_INPUT"),
        ({"workpiece_inverse_mass": [float("nan")]}, "ERR_INPUT"),
        ({"q": [0.3, -0.01, -0.4]}, "ERR_LIMITS"),  # the elbow below 0
        ({"q": [0.3, 1.2, 1.3]}, "ERR_LIMITS"),  # the wrist past 1.222
        ({"q": [0.0, 0.0, 0.0], "workpiece_inverse_mass": [0.0]}, "ERR_SINGULAR"),  # stretched along +x, a rigid wall
        ({"speed": [1e308], "restitution": [1.0]}, "ERR_OUTPUT"),  # (1 + e) |v| overflows
    ],
)
def test_each_fault_returns_its_code(checked, change, code):
    """impulse: each fault made on purpose gives its documented code; 1 to 3 write nothing."""
    _, lib, fns = checked
    case = {**VALID, **{k: v for k, v in change.items() if k != "null"}}
    rc, got = call(lib, fns["impulse"], case, null_input=change.get("null"))
    assert rc == CODES[code]
    if CODES[code] in (1, 2, 3):
        assert all(np.all(v == 7.0) for v in got.values()), "an output was written"
    if code == "ERR_SINGULAR":
        assert got["mobility"][0] * 5.074 * 1e10 <= 1


def test_limits_tolerance_and_full_turn_joint(checked):
    """Within 1e-6 of a limit passes (the runtime's tolerance); the shoulder's full turn is never checked."""
    _, lib, fns = checked
    assert call(lib, fns["impulse"], {**VALID, "q": [0.3, -5e-7, -0.4]})[0] == 0
    assert call(lib, fns["impulse"], {**VALID, "q": [3.14159, 1.2, -0.4]})[0] == 0


def _body_positions_in_place(lib, entry) -> np.ndarray:
    """body_positions writing the frame origins over the buffer that holds its posture (q in its first 3 doubles)."""
    buf = np.zeros(entry["outputs"][0]["shape"][0] * entry["outputs"][0]["shape"][1])
    buf[:3] = VALID["q"]
    com = np.zeros(entry["outputs"][1]["shape"][0] * entry["outputs"][1]["shape"][1])
    fn = getattr(lib, entry["symbol"])
    fn.argtypes, fn.restype = [ctypes.c_void_p] * 4, ctypes.c_int
    assert fn(buf.ctypes.data, buf.ctypes.data, com.ctypes.data, None) == 0
    return np.concatenate([buf, com])


def test_checked_outputs_may_alias_inputs_unchecked_may_not(checked, tmp_path):
    """body_positions writing its frame origins over its own posture: the checked API copies its inputs
    first (the same answer); casadi's code writes the base origin before it reads q (a different
    answer), which is why only the checked header says outputs may alias inputs."""
    _, lib, fns = checked
    _, separate = call(lib, fns["body_positions"], VALID)
    want = np.concatenate([separate["frame_origins"], separate["com_positions"]])
    np.testing.assert_array_equal(_body_positions_in_place(lib, fns["body_positions"]), want)
    plain = export_package(model_artifact("human_arm"), tmp_path / "plain", functions=["body_positions"])
    plib, pent = build(plain), entries(plain)
    got = call(plib, pent["body_positions"], VALID)[1]
    np.testing.assert_array_equal(np.concatenate([got["frame_origins"], got["com_positions"]]), want)
    assert not np.allclose(_body_positions_in_place(plib, pent["body_positions"]), want), "unchecked code allowed aliasing: say so"
    assert "Outputs may alias inputs" not in (plain / "human_arm.h").read_text()


def test_step_equals_the_calls_it_replaces_and_costs_less(checked):
    """One step = cutting_dynamics, contact_position, contact_velocity and impulse at the contact's own speed along n."""
    pkg, lib, fns = checked
    v = call(lib, fns["contact_velocity"], VALID)[1]["contact_velocity"]
    case = {**VALID, "direction": list(2.0 * v / np.linalg.norm(v) + [0.1, -0.2])}  # moving towards the workpiece
    rc, step = call(lib, fns["step"], case)
    assert rc == 0
    got = {}
    for name in PARTS[:3]:
        got.update(call(lib, fns[name], case)[1])
    n = np.array(case["direction"]) / np.linalg.norm(case["direction"])
    speed = max(float(n @ got["contact_velocity"]), 0.0)
    got.update(call(lib, fns["impulse"], {**case, "speed": [speed]})[1])
    assert speed > 0.1
    for k, v in step.items():
        np.testing.assert_allclose(v, got[k], rtol=1e-13, atol=1e-15, err_msg=k)
    art = with_step(model_artifact("human_arm"))
    parts = sum(art.functions[p].n_instructions() for p in PARTS)
    assert art.functions["step"].n_instructions() < parts

    def trig(name):
        return len(re.findall(r"\b(sin|cos)\(", (pkg / f"human_arm_{name}.c").read_text()))

    assert trig("step") < sum(trig(p) for p in PARTS) / 2, "the step recomputes the sines and cosines"
    assert f"against {parts} for" in (pkg / "human_arm.h").read_text()


def test_checked_header_documents_codes_and_limits(checked):
    pkg, _, _ = checked
    header = (pkg / "human_arm.h").read_text()
    for name, value, _ in RETURN_CODES:
        assert f"#define HUMAN_ARM_{name} {value}" in header
    assert "#define HUMAN_ARM_UPPER_LIMITS {3.1416, 2.7925, 1.222}" in header
    assert "Outputs may alias inputs" in header
    proc = subprocess.run(["cc", *STRICT, "-o", "example", "example.c", "lib.so", "-lm", "-Wl,-rpath,$ORIGIN"], cwd=pkg, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    run = subprocess.run([str(pkg / "example")], capture_output=True, text=True)
    assert run.returncode == 0 and "impulse F_imp" in run.stdout
    bad = subprocess.run([str(pkg / "example"), "0.3", "-1", "0"], capture_output=True, text=True)
    assert bad.returncode == 1 and "return code 3" in bad.stderr


# ----------------------------------------------------------------------------- bare metal

ARM = shutil.which("arm-none-eabi-gcc")
CORES = {
    "cortex-m4f": ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"],
    "cortex-m7": ["-mcpu=cortex-m7", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv5-d16"],
}
LIBM_FLOAT = {"sinf", "cosf", "tanf", "asinf", "acosf", "atanf", "atan2f", "expf", "logf", "powf", "sqrtf", "fabsf", "fmaxf", "fminf"}


@pytest.fixture(scope="module")
def float_checked(tmp_path_factory):
    """The human arm's float, checked package of the impulse and the step (rendered alone: no host measurement)."""
    art = with_step(model_artifact("human_arm"))
    files = render(plan_export(art, functions=["impulse", "step"], precision="float", checks=True))
    root = tmp_path_factory.mktemp("bare")
    for name, text in files.items():
        (root / name).write_text(text)
    return root


@pytest.mark.skipif(ARM is None, reason="no arm-none-eabi-gcc (Debian's gcc-arm-none-eabi)")
@pytest.mark.parametrize("core", sorted(CORES))
def test_float_library_compiles_for_cortex_m_and_needs_only_libm(float_checked, tmp_path, core):
    """The float, checked library with the step: strict flags for bare metal, undefined symbols only libm's
    float functions (no __aeabi_d* double emulation, no errno with -fno-math-errno)."""
    pkg = float_checked
    sources = json.loads((pkg / EXPORT_JSON).read_text())["sources"]
    undefined = set()
    for src in sources:
        obj = str(tmp_path / (src[:-2] + ".o"))
        proc = subprocess.run([ARM, *CORES[core], *STRICT, "-c", src, "-o", obj], cwd=pkg, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        nm = subprocess.run(["arm-none-eabi-nm", "-u", obj], capture_output=True, text=True, check=True)
        undefined |= {ln.split()[-1] for ln in nm.stdout.splitlines() if ln.strip()}
    assert undefined <= LIBM_FLOAT, sorted(undefined - LIBM_FLOAT)
    assert undefined, "no libm call at all: the trigonometry went missing"


# ----------------------------------------------------------------------------- caller work, measurements


def test_caller_work_holds_the_intermediates_and_is_required(checked, tmp_path):
    """--work caller: casadi's intermediates in the caller's array (the header sizes it), the same bits, NULL refused."""
    pkg = export_package(model_artifact("human_arm"), tmp_path / "w", functions=["impulse"], checks=True, caller_work=True)
    lib, fns = build(pkg), entries(pkg)
    assert fns["impulse"]["work"] > 10 and "--work caller" in (pkg / "human_arm.h").read_text()
    body = (pkg / "human_arm_impulse.c").read_text()
    assert "w[0]=" in body and not re.search(r"casadi_real a\d+", body)
    rc, got = call(lib, fns["impulse"], VALID)
    assert rc == 0
    want = call(checked[1], checked[2]["impulse"], VALID)[1]
    for k in want:
        np.testing.assert_array_equal(got[k], want[k])
    assert call(lib, fns["impulse"], VALID, null_work=True)[0] == CODES["ERR_NULL"]


def test_measure_states_stack_and_text_and_a_failing_compiler_writes_nothing(tmp_path):
    """--measure: one stack and .text line per function (from gcc's -fstack-usage); a compiler that
    fails is one line, exit status 2, and no package."""
    env = {**os.environ, "CC": "false"}
    out = tmp_path / "m"
    proc = subprocess.run([sys.executable, "-m", "impulsekit.cli", "export-c", "human_arm", "--out", str(out), "--measure", "--functions", "impulse"],
                          capture_output=True, text=True, env=env, cwd=ROOT)  # fmt: skip
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "false exited with status 1" in proc.stderr
    assert not out.exists()
    pkg = export_package(model_artifact("human_arm"), out, functions=["gravity"], measure=True)
    lines = re.findall(r" \* stack (\d+) bytes \((\w+)\), \.text (\d+) bytes", (pkg / "human_arm.h").read_text())
    assert len(lines) == 1 and all(int(s) > 0 and int(t) > 200 for s, _, t in lines)


# ----------------------------------------------------------------------------- extras for a 7-joint controller

@pytest.fixture(scope="module")
def spatial3(derive_spec):
    """A seeded random 3-joint spatial arm (one prismatic joint) with its extras, and Pinocchio's model. The math
    is the same at 7 joints; a random 7-joint arm takes 15 s to derive on the shared test machine, this one 2."""
    pytest.importorskip("pinocchio")
    from impulsekit.codegen.extras import with_extras
    from tests.support import randomarms as ra

    arm = ra.spatial_arm(31, n=3, prismatic=1, fixed=False, massless=False, tool=False)
    model = derive_spec(str(arm.urdf_path()), **arm.derive_kwargs())
    pin_model, frame = arm.pinocchio()
    return arm, pin_model, frame, with_extras(model_artifact(model), ["spatial_jacobian", "coriolis"]), model


def test_spatial_jacobian_and_coriolis_against_pinocchio(spatial3):
    """The 6 x n contact-frame Jacobian equals Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian, its drift
    J' q' a central difference of it along q'; C(q, q') equals Pinocchio's Coriolis matrix, C q' the
    runtime's velocity term q'^T P* q', and I*' - 2 C is skew-symmetric (I*' by central difference);
    the C from I*'s derivatives (models without P*) equals the one from P*."""
    import pinocchio as pin

    from impulsekit.codegen.extras import coriolis_function

    rarm, model, fid, art, arm = spatial3
    n = rarm.n
    data = model.createData()
    rng = np.random.default_rng(31)
    no_p = coriolis_function(replace(art, functions={k: v for k, v in art.functions.items() if k != "inertia_power"}))

    def jac(q):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        return pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)

    for q in rarm.random_q(rng, 3):
        qd = rng.normal(size=n)
        sj = art.functions["spatial_jacobian"](q=q, qd=qd)
        j, drift_got = np.array(sj["spatial_jacobian"]), np.array(sj["spatial_drift"]).ravel()
        np.testing.assert_allclose(j, jac(q), atol=1e-12)
        h = 1e-6
        drift = (jac(q + h * qd) - jac(q - h * qd)) / (2 * h) @ qd
        np.testing.assert_allclose(drift_got, drift, atol=1e-7)
        c = np.array(art.functions["coriolis"](q=q, qd=qd)["coriolis"])
        np.testing.assert_allclose(c, pin.computeCoriolisMatrix(model, data, q, qd), atol=1e-10)
        np.testing.assert_allclose(np.array(no_p(q=q, qd=qd)["coriolis"]), c, atol=1e-10)
        p = arm.inertia_power(q)
        np.testing.assert_allclose(c @ qd, np.einsum("jkl,k,l->j", p.reshape(n, n, n), qd, qd), atol=1e-10)
        mdot = (arm.inertia(q + h * qd) - arm.inertia(q - h * qd)) / (2 * h)
        np.testing.assert_allclose(mdot - 2 * c, -(mdot - 2 * c).T, atol=1e-7)


def test_extras_in_the_c_package_equal_casadi(tmp_path):
    """The planar human arm's extras through the exported C (3 x n: x, y and the rotation about z) equal casadi's."""
    from impulsekit.codegen.extras import with_extras

    pkg = export_package(model_artifact("human_arm"), tmp_path / "c", functions=["gravity"], extras=["spatial_jacobian", "coriolis"])
    lib, fns = build(pkg), entries(pkg)
    art = with_extras(model_artifact("human_arm"), ["spatial_jacobian", "coriolis"])
    for name in ("spatial_jacobian", "coriolis"):
        rc, got = call(lib, fns[name], VALID)
        assert rc == 0
        for out, want in reference(art.functions[name], VALID).items():
            np.testing.assert_allclose(got[out], want, rtol=1e-14, atol=1e-15)
    j = call(lib, fns["spatial_jacobian"], VALID)[1]["spatial_jacobian"].reshape(3, 3).T
    np.testing.assert_allclose(j[2], [1.0, 1.0, 1.0])  # a planar arm's angle is the sum of its joints
    header = (pkg / "human_arm.h").read_text()
    assert "int human_arm_coriolis(const double *q, const double *qd, double *coriolis, double *work);" in header
    assert "--extra spatial_jacobian coriolis" in header


def test_extras_refuse_a_closed_chain(tmp_path):
    from impulsekit.core.errors import ExportError

    with pytest.raises(ExportError, match="expected a serial model, got the closed chain five_bar"):
        export_package(model_artifact("five_bar"), tmp_path / "c", extras=["coriolis"])
    assert not (tmp_path / "c").exists()


# ----------------------------------------------------------------------------- the loop example

STROKE = ROOT / "tests" / "data" / "trajectory" / "human_arm_stroke.csv"
"""An 8-knot stroke of `impulsekit trajectory human_arm --line 0.4,0.65 --height -0.4,0 --knots 8` (the CSV it wrote)."""


def test_loop_example_tracks_a_trajectory_stroke(tmp_path):
    """loop.c (--loop) builds with the package's Makefile under the strict flags and tracks the stroke: the
    contact within 0.5 mm at 4 kHz; the error falls with the square of the step (it is the held torque's,
    not a modelling error); a tolerance below it is exit status 1, a missing column status 2 with one line."""
    pkg = export_package(model_artifact("human_arm"), tmp_path / "c", functions=["gravity"], loop=True)
    proc = subprocess.run(["make", "-s", "-j2", "-C", str(pkg), "CFLAGS=" + " ".join(STRICT), "loop"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr

    def run(*args):
        return subprocess.run([str(pkg / "loop"), str(STROKE), *args], capture_output=True, text=True)

    errors = {}
    for rate in (1000, 4000):
        out = run("1,0", "5e-4", str(rate))
        m = re.search(r"contact error (\S+) m", out.stdout)
        errors[rate] = float(m.group(1))
        assert out.returncode == (0 if errors[rate] <= 5e-4 else 1)
    assert errors[4000] <= 5e-4 and errors[1000] / errors[4000] > 8
    assert run("1,0", "1e-9", "4000").returncode == 1
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,q:arm/shoulder\n0,0\n1,0\n")
    out = subprocess.run([str(pkg / "loop"), str(bad)], capture_output=True, text=True)
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "no column q:arm/elbow" in out.stderr
