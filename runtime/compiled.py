"""A loaded model's C: exported as a package (:func:`export_c`), or built once into a cached shared library.

``ik.load(name, compiled=True)`` evaluates through this module instead of casadi's
virtual machine. Nothing here imports sympy; the C is :mod:`impulsekit.codegen`'s package, the
exact code a controller gets, rendered from the model's in-memory artifact
(:func:`model_artifact`), plus a small runtime file with one batch loop that splits N cases
over threads (pthreads, :mod:`impulsekit.codegen.threaded_loop`).

- **On demand.** Each function is its own library (the package planned for that function
  alone: its unit, the common unit and the batch file), built on its first call; the load
  builds :data:`EAGER` (the impulse) so that a failing compiler is said at once. A library's
  units compile in parallel, one compiler process each, then link.

- **Cache.** The library is built once per content: its directory is named by the sha256 of
  every byte of C compiled (each rendered file's UTF-8 bytes, exactly as written; the batch
  file with its key placeholder, :func:`cache_key`), the compiler (path and ``--version``) and
  the flags (one entry per function), under
  ``$IMPULSEKIT_CACHE``, else ``$XDG_CACHE_HOME/impulsekit``, else ``~/.cache/impulsekit``.
  It is built in a temporary directory and renamed into place, so concurrent builds and
  interrupted ones never leave a half-written library. ``build.json``, written after the
  library in one step, records the library's sha256; a cached library is loaded only when
  its bytes match it (checked before ``dlopen``, so a truncated, garbled or swapped file
  cannot crash the process or run a constructor) and is rebuilt otherwise. A library that
  loads but does not carry its key is rebuilt too.
- **Compiler.** ``$CC`` (split like a shell word list), else the first of ``cc``, ``gcc``,
  ``clang`` on the PATH. None found: :func:`compile_model` returns None and the model stays
  on the virtual machine with a logged warning. A compiler that fails raises
  :class:`CompileError` carrying its stderr (at the load for the impulse, at the first call
  for any other function). The flags (:data:`CFLAGS`) keep IEEE semantics (no fast-math, ISO
  C so no FMA contraction): the library agrees with the virtual machine to rounding.
- **Calls.** One case goes through casadi's ``Function.buffer()`` on the library
  (``casadi.external``): inputs packed into fixed buffers, one trigger, no allocation (cheaper
  than a ctypes call with prebuilt arguments: ``bench/reports/c.md``).
  A batch goes through ctypes (which releases the GIL) into the C loop, which reads the numpy
  arrays in place and writes the outputs in place, one thread per :data:`CASES_PER_THREAD`
  cases up to the usable cores (``$IMPULSEKIT_THREADS`` caps it).
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import logging
import os
import shlex
import shutil
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from impulsekit.catalog import resolve
from impulsekit.codegen.escape import c_identifier
from impulsekit.codegen.package import EXPORT_JSON, check_out_dir, export_package, render
from impulsekit.codegen.plan import check_prefix, plan_export
from impulsekit.codegen.threaded_loop import KEY_PLACEHOLDER, MAX_THREADS, render_runtime
from impulsekit.core.artifact import ModelArtifact, file_sha256, load_artifact
from impulsekit.core.buffers import BufferedFunction
from impulsekit.core.errors import CompiledEvaluationError, CompileError, ExportError, ImpulsekitError, InputError  # noqa: F401  (re-exported)

log = logging.getLogger(__name__)

OPT_LEVEL = "-O2"
"""The optimisation level of the runtime library, chosen by measurement (``bench/bench_python.py``,
``bench/reports/python.md``, two runs on a shared machine at load 12-15): on the Panda-like
impulse -O2's median time per case was 0.86x -O3's and 0.75x -O1's in both runs; at 20 joints
the runs disagreed (-O2 2 % ahead of -O3, then -O3 34 % ahead). The compiler's CPU time grows
-O1 < -O2 < -O3 (0.5-0.7x and 0.75-0.9x of -O3's). Since a load builds only the functions it
uses (:class:`impulsekit.core.artifact.LazyFunctions`), the impulse's compile is most of a
compiled first load at 20 joints: the same report measures both."""
CFLAGS = (OPT_LEVEL, "-std=c99", "-fPIC", "-pthread")
"""Flags of each unit's compile. ``-std=c99`` (not gnu99) also turns FMA contraction off."""
LDFLAGS = ("-shared", "-pthread", "-Wl,-Bsymbolic")
"""Flags of the link. ``-Bsymbolic``: each function's library calls its own helpers, never a
same-named one of another function's library loaded before it."""
EAGER = ("impulse",)
"""The functions built when the model is loaded (what :meth:`impulsekit.model.Model.impulse`
calls); every other one is built on its first call."""

ENV_CACHE = "IMPULSEKIT_CACHE"
ENV_THREADS = "IMPULSEKIT_THREADS"
CASES_PER_THREAD = 4096
"""A batch gets one more thread per this many cases (a thread costs tens of microseconds)."""
RUNTIME_C = "{prefix}_runtime.c"
LIBRARY = "lib{prefix}_runtime.so"
BUILD_JSON = "build.json"


# ----------------------------------------------------------------------------- compiler and cache


def cache_dir() -> Path:
    """The folder of the compiled-library cache.

    Returns
    -------
    pathlib.Path
        ``$IMPULSEKIT_CACHE``, else ``$XDG_CACHE_HOME/impulsekit``, else ``~/.cache/impulsekit``.
    """
    env = os.environ.get(ENV_CACHE, "").strip()
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME", "").strip()
    if xdg and os.path.isabs(os.path.expanduser(xdg)):  # the XDG spec: a relative path is to be ignored
        return Path(xdg).expanduser() / "impulsekit"
    return Path.home() / ".cache" / "impulsekit"


def find_compiler() -> list[str] | None:
    """The C compiler as an argument list: ``$CC``, else cc, gcc or clang.

    Returns
    -------
    list of str or None
        The compiler command (``$CC`` split like a shell word list); None when there is none.
    """
    cc = os.environ.get("CC", "").strip()
    if cc:
        try:
            argv = shlex.split(cc)
        except ValueError:
            argv = [cc]
        exe = shutil.which(argv[0]) if argv else None
        return [exe, *argv[1:]] if exe else None
    for name in ("cc", "gcc", "clang"):
        exe = shutil.which(name)
        if exe:
            return [exe]
    return None


_VERSIONS: dict[tuple[str, ...], str] = {}


def compiler_version(cc: list[str]) -> str:
    """First line of ``cc --version`` (part of the cache key).

    Parameters
    ----------
    cc : list of str
        The compiler command.

    Returns
    -------
    str
        The version line; ``"unknown"`` when it says nothing.
    """
    key = tuple(cc)
    if key not in _VERSIONS:
        try:
            proc = subprocess.run([*cc, "--version"], capture_output=True, text=True, timeout=60)
            lines = (proc.stdout or proc.stderr).strip().splitlines()
            _VERSIONS[key] = lines[0] if proc.returncode == 0 and lines else "unknown"
        except (OSError, subprocess.SubprocessError):
            _VERSIONS[key] = "unknown"
    return _VERSIONS[key]


def default_threads() -> int:
    """Threads for batch evaluation: ``$IMPULSEKIT_THREADS``, else the usable cores.

    Returns
    -------
    int
        Between 1 and ``MAX_THREADS``; an unparsable ``$IMPULSEKIT_THREADS`` is logged and ignored.
    """
    env = os.environ.get(ENV_THREADS, "").strip()
    if env:
        try:
            return max(1, min(MAX_THREADS, int(env)))
        except ValueError:
            log.warning("%s=%r is not a whole number; using every available core", ENV_THREADS, env)
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n = os.cpu_count() or 1
    return max(1, min(MAX_THREADS, n))


# ----------------------------------------------------------------------------- the model's C


def model_artifact(model) -> ModelArtifact:
    """The in-memory artifact of a model.

    Parameters
    ----------
    model : Model, str or os.PathLike
        A loaded :class:`impulsekit.model.Model`, a model name or a ``generated/<model>/`` folder.

    Returns
    -------
    impulsekit.core.artifact.ModelArtifact
        The model's manifest and casadi functions.
    """
    if isinstance(model, ModelArtifact):
        return model
    if hasattr(model, "manifest") and hasattr(model, "function"):
        functions = {name: model.function(name) for name in model.manifest["functions"]}
        return ModelArtifact.from_manifest(model.manifest, functions, source=str(model.path))
    return load_artifact(resolve(model))


def function_artifact(model, name: str, function=None) -> ModelArtifact:
    """The artifact of one function of a loaded model: what its own library is built from.

    The manifest's facts (joints, limits, units) with that function alone, so the library's C,
    and so its cache key, depends on that function only.

    Parameters
    ----------
    model : Model
        A loaded :class:`impulsekit.model.Model` (its ``manifest``, ``path`` and ``function``).
    name : str
        The function's name.
    function : casadi.Function, optional
        The function itself, when the model has not loaded it yet (default ``model.function(name)``).

    Returns
    -------
    impulsekit.core.artifact.ModelArtifact
        The artifact holding that function.
    """
    mf = model.manifest
    f = function if function is not None else model.function(name)
    return ModelArtifact.from_manifest({**mf, "functions": {name: mf["functions"][name]}}, {name: f}, source=str(model.path))


def export_c(model, out_dir: str | os.PathLike, prefix: str | None = None, functions=None) -> Path:
    """Export a model as a self-contained C package.

    See :mod:`impulsekit.codegen.package` for what the package holds (sources, header, example,
    Makefile, README and ``export.json``).

    Parameters
    ----------
    model : Model, str or os.PathLike
        A loaded :class:`impulsekit.model.Model`, a model name or a ``generated/<model>/`` folder.
    out_dir : str or os.PathLike
        The package directory to create; a folder holding something the export did not make is
        refused.
    prefix : str, optional
        The C symbol prefix (default the model's name, see :func:`library_prefix`).
    functions : list of str, optional
        The generated functions to export (default all).

    Returns
    -------
    pathlib.Path
        The package directory.

    Examples
    --------
    >>> import json, tempfile
    >>> from pathlib import Path
    >>> from impulsekit.compiled import export_c
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     pkg = export_c("human_arm", Path(tmp) / "c", functions=["impulse"])
    ...     meta = json.loads((pkg / "export.json").read_text())
    ...     files = sorted(p.name for p in pkg.iterdir())
    >>> meta["prefix"], "human_arm.h" in files
    ('human_arm', True)
    """
    check_out_dir(out_dir)  # a bad --out fails before the model is even loaded
    return export_package(model_artifact(model), out_dir, prefix=prefix, functions=functions)


# ----------------------------------------------------------------------------- build


def library_prefix(name: str) -> str:
    """The model's name as the library's symbol prefix.

    Parameters
    ----------
    name : str
        The model's name.

    Returns
    -------
    str
        ``name``, unless it is a C keyword or starts with casadi (then prefixed).
    """
    try:
        return check_prefix(name)
    except ExportError:
        return check_prefix(f"ik_{name}")


@dataclass(frozen=True)
class Build:
    """A built (or cached) library and what it holds.

    Parameters
    ----------
    library : pathlib.Path
        The shared library.
    key : str
        The cache key (sha256 of sources, compiler and flags).
    prefix : str
        The C symbol prefix.
    functions : dict
        The exported functions' entries (names, inputs, outputs) by name.
    compiled_now : bool
        True when this call compiled it (False: found in the cache).
    sha256 : str, default ""
        The library's sha256, as recorded in ``build.json``.
    """

    library: Path
    key: str
    prefix: str
    functions: dict  # name -> export.json entry plus "index", "n_in", "n_out", "sz_w"
    compiled_now: bool
    sha256: str = ""  # of the library, recorded in build.json when it was built; checked before every load


def verified_sha256(entry: Path, library: Path, key: str) -> str | None:
    """The library's recorded sha256 when the cache entry is intact, else None.

    Nothing is loaded here: a truncated, garbled or swapped library is found by its bytes
    alone, before ``dlopen`` could crash the process or run a constructor.

    Parameters
    ----------
    entry : pathlib.Path
        The cache entry's folder (holding ``build.json``).
    library : pathlib.Path
        The shared library in it.
    key : str
        The cache key ``build.json`` must name.

    Returns
    -------
    str or None
        The hex digest when build.json names ``key`` and the hash matches, else None.
    """
    try:
        info = json.loads((entry / BUILD_JSON).read_text(encoding="utf-8"))
        want = info.get("library_sha256") if isinstance(info, dict) and info.get("key") == key else None
        if isinstance(want, str) and library.is_file() and not library.is_symlink() and file_sha256(library) == want:
            return want
    except (OSError, ValueError):
        pass
    return None


def _discard(entry: Path) -> None:
    """Move a damaged cache entry aside (one rename, so no half-deleted entry is ever seen) and delete it."""
    trash = entry.with_name(f".trash-{entry.name}-{os.getpid()}-{threading.get_ident()}")
    try:
        entry.rename(trash)
    except OSError:
        return  # gone already, or replaced by a concurrent build
    shutil.rmtree(trash, ignore_errors=True)


def _function_table(info: dict) -> list[dict]:
    """export.json's functions, numbered for the batch loop's table."""
    table = []
    for index, name in enumerate(info["functions"]):
        entry = dict(info["functions"][name])
        entry.update(index=index, name=name, n_in=len(entry["inputs"]), n_out=len(entry["outputs"]), sz_w=entry["work"])
        table.append(entry)
    return table


def cache_key(files: dict[str, str], cc: list[str], cc_version: str) -> tuple[str, dict]:
    """The cache key of a library: the sha256 of every byte of its C, the compiler and the flags.

    Parameters
    ----------
    files : dict of str to str
        Every rendered file by name (the package's and the batch file, holding
        :data:`~impulsekit.codegen.threaded_loop.KEY_PLACEHOLDER`), as :func:`build_library`
        writes them: UTF-8.
    cc : list of str
        The compiler command.
    cc_version : str
        Its :func:`compiler_version`.

    Returns
    -------
    key : str
        The hex sha256 of ``ident``'s canonical JSON.
    ident : dict
        What the key covers: ``sources`` (each file's name and the sha256 of its bytes), ``cc``,
        ``cc_version``, ``cflags``, ``ldflags``; recorded in ``build.json``.
    """
    ident = {
        "sources": {name: hashlib.sha256(text.encode("utf-8")).hexdigest() for name, text in sorted(files.items())},
        "cc": cc,
        "cc_version": cc_version,
        "cflags": list(CFLAGS),
        "ldflags": list(LDFLAGS),
    }
    return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest(), ident


def build_library(model, cache: str | os.PathLike | None = None, cc: list[str] | None = None, functions=None) -> Build:
    """Build (or find in the cache) the shared library of a model's exported C plus the batch loop.

    Parameters
    ----------
    model : Model, ModelArtifact, str or os.PathLike
        A loaded :class:`impulsekit.model.Model` (or its artifact), a model name or a
        ``generated/<model>/`` folder.
    cache : str or os.PathLike, optional
        The cache folder (default :func:`cache_dir`).
    cc : list of str, optional
        The compiler command (default :func:`find_compiler`; the caller handles a missing
        compiler, see :func:`compile_model`).
    functions : list of str, optional
        The functions the library holds (default every one of the model).

    Returns
    -------
    Build
        The library and what it holds.

    Raises
    ------
    CompileError
        The compiler fails (its stderr attached).
    ExportError
        The model's C cannot be made: a name that is not a C identifier, a joint name or unit
        that no C string can hold (:mod:`impulsekit.codegen.escape`).
    """
    cc = cc or find_compiler()
    if cc is None:
        raise CompileError("no C compiler: set CC or install cc, gcc or clang", [], None, "")
    name, prefix, files, key, ident, root, final, lib, functions = _entry(model, cc, cache, functions)
    if final.exists():
        sha = verified_sha256(final, lib, key)
        if sha is not None:
            log.debug("compiled %s: cached %s", name, lib)
            return Build(lib, key, prefix, functions, False, sha)
        log.warning("cached %s does not match the hash recorded when it was built; rebuilding it", lib)
        _discard(final)
    try:
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".build-{name}-", dir=root))
    except OSError as exc:
        raise CompileError(f"compiling {name}: cannot write the cache {root} ({exc.strerror or exc})", [], None, "") from None
    try:
        sha = _compile_into(tmp, name, prefix, files, cc, key, ident)
        if not _install(tmp, final, lib, key):
            sha = verified_sha256(final, lib, key)  # a concurrent build got there first: use its library
            if sha is None:
                raise CompileError(f"compiling {name}: could not install the library in {final}", [], None, "")
    except OSError as exc:
        raise CompileError(f"compiling {name}: cannot write the cache {root} ({exc.strerror or exc})", [], None, "") from None
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return Build(lib, key, prefix, functions, True, sha)


def _entry(model, cc: list[str], cache, functions) -> tuple:
    """What a library's cache entry is: its C rendered, its key, its folder (nothing written)."""
    art = model_artifact(model)
    name = c_identifier(art.name, "model")  # names the cache entry's folder
    prefix = library_prefix(name)
    plan = plan_export(art, prefix=prefix, functions=functions)
    files = render(plan)
    info = json.loads(files[EXPORT_JSON])
    table = _function_table(info)
    files[RUNTIME_C.format(prefix=prefix)] = render_runtime(prefix, table)
    key, ident = cache_key(files, cc, compiler_version(cc))
    files[RUNTIME_C.format(prefix=prefix)] = files[RUNTIME_C.format(prefix=prefix)].replace(KEY_PLACEHOLDER, key)
    root = Path(cache) if cache is not None else cache_dir()
    final = root / f"{name}-{key[:24]}"
    return name, prefix, files, key, ident, root, final, final / LIBRARY.format(prefix=prefix), {e["name"]: e for e in table}


def cached_library(model, name: str, cache: str | os.PathLike | None = None, threads: int | None = None) -> CompiledLibrary | None:
    """Function ``name``'s library when the cache holds it fresh (built from these very bytes of C), else None; never compiles.

    What the default API's batches use when a ``compiled=True`` load (in any process) has
    built the function: the key covers every byte of its C, the compiler and the flags, so a
    library found is the one this model, this impulsekit and this compiler would build. A
    cache holding no entry of the model answers None without rendering any C.

    Parameters
    ----------
    model : Model
        The loaded model.
    name : str
        The function's name.
    cache : str or os.PathLike, optional
        The cache folder (default :func:`cache_dir`).
    threads : int, optional
        Threads for batches (default :func:`default_threads`).

    Returns
    -------
    CompiledLibrary or None
        The loaded library, verified (its bytes, then its key); None without a compiler, a
        fresh entry, or when it does not load.
    """
    root = Path(cache) if cache is not None else cache_dir()
    try:
        mname = c_identifier(model.name, "model")
        if not any(root.glob(f"{mname}-*")):
            return None
        cc = find_compiler()
        if cc is None:
            return None
        _, prefix, _, key, _, _, final, lib, functions = _entry(function_artifact(model, name), cc, cache, [name])
        sha = verified_sha256(final, lib, key)
        if sha is None:
            return None
        return CompiledLibrary(Build(lib, key, prefix, functions, False, sha), threads=threads)
    except (OSError, ImpulsekitError) as exc:
        log.debug("%s: no cached library of %s (%s)", getattr(model, "name", model), name, exc)
        return None


def _compile_into(tmp: Path, name: str, prefix: str, files: dict, cc: list[str], key: str, ident: dict) -> str:
    """Compile the library in ``tmp``, its units in parallel; then write build.json (with the library's sha256) atomically. Returns the hash."""
    sources = [*json.loads(files[EXPORT_JSON])["sources"], RUNTIME_C.format(prefix=prefix)]  # one unit per function
    for fname in [f"{prefix}.h", *sources]:  # kept beside the library: what it was built from, the bytes cache_key hashed
        (tmp / fname).write_bytes(files[fname].encode("utf-8"))
    objects = [f"{Path(src).stem}.o" for src in sources]
    compiles = [[*cc, *CFLAGS, "-c", src, "-o", obj] for src, obj in zip(sources, objects)]
    link = [*cc, *LDFLAGS, "-o", LIBRARY.format(prefix=prefix), *objects, "-lm"]
    size_kb = sum(len(files[s]) for s in sources) // 1024
    t0 = time.perf_counter()
    _run_all(name, compiles, tmp, size_kb)  # the units at once (the largest decides the wall time)
    _run_all(name, [link], tmp, size_kb)
    elapsed = time.perf_counter() - t0
    lib = tmp / LIBRARY.format(prefix=prefix)
    if not lib.is_file():
        raise CompileError(f"compiling {name}: {cc[0]} wrote no library", link, 0, "")
    for obj in objects:
        (tmp / obj).unlink(missing_ok=True)
    sha = file_sha256(lib)
    held = list(json.loads(files[EXPORT_JSON])["functions"])
    info = {"model": name, "functions": held, "key": key, "commands": [*compiles, link], "compile_seconds": round(elapsed, 3), "library_sha256": sha, **ident}
    part = tmp / f".{BUILD_JSON}.part"
    part.write_text(json.dumps(info, indent=2, sort_keys=True) + "\n")
    os.replace(part, tmp / BUILD_JSON)  # after the library, in one step: build.json never describes a half-written .so
    log.info("compiled %s with %s in %.2f s: %s", name, cc[0], elapsed, lib.name)
    return sha


def _run_all(name: str, commands: list[list[str]], cwd: Path, size_kb: int) -> None:
    """Run compiler commands side by side; the first that fails raises :class:`CompileError` with its stderr (the others are stopped)."""
    procs: list[subprocess.Popen] = []
    done: set[int] = set()
    try:
        for cmd in commands:
            try:
                procs.append(subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
            except OSError as exc:
                raise CompileError(f"compiling {name}: cannot run {cmd[0]} ({exc.strerror or exc})", cmd, None, "") from None
        for k, (cmd, proc) in enumerate(zip(commands, procs)):
            out, err = proc.communicate()
            done.add(k)
            if proc.returncode != 0:
                raise CompileError(f"compiling {name}: {cmd[0]} exited with status {proc.returncode} on {size_kb} kB of generated C",
                                   cmd, proc.returncode, err or out)
    finally:
        for k, proc in enumerate(procs):  # a failure stops the rest; every pipe is closed
            if k not in done:
                if proc.poll() is None:
                    proc.kill()
                proc.communicate()


def _install(tmp: Path, final: Path, lib: Path, key: str) -> bool:
    """Rename the finished build into place; False when a concurrent build's intact entry is there already."""
    for _ in range(2):
        try:
            tmp.rename(final)
            return True
        except OSError:
            if verified_sha256(final, lib, key) is not None:
                return False
            _discard(final)  # a damaged entry in the way
    return False


# ----------------------------------------------------------------------------- evaluation

_P = ctypes.c_void_p
_LL = ctypes.c_longlong


def _check_unchanged(library: Path, sha256: str) -> None:
    """Refuse to load ``library`` unless its bytes still have the hash recorded when it was built."""
    try:
        ok = bool(sha256) and file_sha256(library) == sha256
    except OSError:
        ok = False
    if not ok:
        raise CompiledEvaluationError(f"{library}: not the library impulsekit built (its sha256 differs from build.json); not loaded")


class PointCall(BufferedFunction):
    """One function of the library evaluated at one case through casadi's zero-copy ``Function.buffer()``.

    :class:`impulsekit.core.buffers.BufferedFunction` on the library's function
    (``casadi.external``), loaded only after the library's bytes are checked: inputs packed
    into one preallocated array (inputs in order, each column-major), outputs read from
    another; its lock makes a shared instance safe across Python threads.

    Parameters
    ----------
    library : pathlib.Path
        The shared library.
    entry : dict
        The function's entry of the build (name, inputs, outputs and their sizes).
    sha256 : str
        The library's verified sha256.
    """

    def __init__(self, library: Path, entry: dict, sha256: str):
        _check_unchanged(library, sha256)
        super().__init__(ca.external(entry["casadi_symbol"], str(library)))

    def arrays(self, inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Evaluate with inputs as arrays.

        Parameters
        ----------
        inputs : dict of str to ndarray
            Each input as a (1, size) array, by name.

        Returns
        -------
        dict of str to ndarray
            Each output as a (1, rows, cols) array.
        """
        return {name: value[None] for name, value in super().arrays(inputs).items()}


class CompiledLibrary:
    """One built library: its functions in a batch over threads, one case through casadi's buffers.

    Parameters
    ----------
    build : Build
        The built library.
    threads : int, optional
        Threads for batches (default :func:`default_threads`).
    """

    def __init__(self, build: Build, threads: int | None = None):
        self.build = build
        self.library = build.library
        self.threads = threads or default_threads()
        _check_unchanged(build.library, build.sha256)
        self._lib = ctypes.CDLL(str(build.library))
        key_fn = getattr(self._lib, f"{build.prefix}_rt_key")
        key_fn.restype = ctypes.c_char_p
        key_fn.argtypes = []
        got = key_fn().decode()
        if got != build.key:
            raise CompiledEvaluationError(f"{build.library}: carries key {got[:16]}..., expected {build.key[:16]}...")
        self._eval = getattr(self._lib, f"{build.prefix}_rt_eval")
        self._eval.restype = ctypes.c_int
        self._eval.argtypes = [ctypes.c_int, _LL, ctypes.c_int, _P, _P, _P, _P, _P]
        self._points: dict[str, PointCall] = {}
        self._points_lock = threading.Lock()

    def __repr__(self) -> str:
        return f"<compiled {self.build.prefix} ({', '.join(self.build.functions)}): {self.library}, {self.threads} threads>"

    def point(self, name: str) -> PointCall:
        """The one-case caller of function ``name``, made on first use and shared.

        Parameters
        ----------
        name : str
            The function's name.

        Returns
        -------
        PointCall
            The caller.
        """
        p = self._points.get(name)
        if p is None:
            with self._points_lock:
                p = self._points.get(name)
                if p is None:
                    p = self._points[name] = PointCall(self.library, self.build.functions[name], self.build.sha256)
        return p

    def threads_for(self, rows: int) -> int:
        """Threads used for a batch: one per ``CASES_PER_THREAD`` cases, at most ``threads``.

        Parameters
        ----------
        rows : int
            Number of cases N.

        Returns
        -------
        int
            At least 1.
        """
        return max(1, min(self.threads, rows // CASES_PER_THREAD))

    def evaluate(self, name: str, inputs: dict[str, np.ndarray], rows: int) -> dict[str, np.ndarray]:
        """Evaluate function ``name`` for a batch in the C loop (as the VM path).

        Parameters
        ----------
        name : str
            The function's name.
        inputs : dict of str to ndarray
            Each input as a (1 or rows, size) array, by name.
        rows : int
            Number of cases N.

        Returns
        -------
        dict of str to ndarray
            Each output as a (rows, r, c) array.
        """
        entry = self.build.functions[name]
        for a in entry["inputs"]:
            size = a["shape"][0] * a["shape"][1]
            got = inputs[a["name"]]
            if got.ndim != 2 or got.shape[1] != size or got.shape[0] not in (1, rows):
                raise InputError(f"{name}: input {a['name']!r}: expected {size} values per case (1 or {rows} cases), got shape {got.shape}")
        if rows == 1:
            return self.point(name).arrays(inputs)
        keep = []
        in_ptrs, in_strides = [], []
        for a in entry["inputs"]:
            arr = np.ascontiguousarray(inputs[a["name"]], dtype=np.float64)
            keep.append(arr)
            in_ptrs.append(arr.ctypes.data)
            in_strides.append(0 if arr.shape[0] == 1 else arr.shape[1])
        outs, out_ptrs, out_strides = {}, [], []
        for a in entry["outputs"]:
            r, c = a["shape"]
            arr = np.empty((rows, c, r))  # case-major, each case column-major
            outs[a["name"]] = arr
            out_ptrs.append(arr.ctypes.data)
            out_strides.append(r * c)
        threads = self.threads_for(rows)
        work = np.empty(max(1, threads * entry["sz_w"]))
        status = self._eval(
            entry["index"], rows, threads,
            ctypes.cast((_P * len(in_ptrs))(*in_ptrs), _P), ctypes.cast((_LL * len(in_strides))(*in_strides), _P),
            ctypes.cast((_P * len(out_ptrs))(*out_ptrs), _P), ctypes.cast((_LL * len(out_strides))(*out_strides), _P),
            work.ctypes.data,
        )  # fmt: skip
        del keep
        if status != 0:
            raise CompiledEvaluationError(f"{self.library}: {name} over {rows} cases returned status {status}")
        return {k: v.transpose(0, 2, 1) for k, v in outs.items()}


class CompiledModel:
    """The compiled functions of one model, each its own library, built on first use and cached.

    The libraries of :data:`EAGER` are built here; any other on its first call (one build at a
    time per function, shared by every thread).

    Parameters
    ----------
    model : Model
        The loaded model (its ``name``, ``manifest``, ``path`` and ``function``).
    cc : list of str
        The compiler command.
    cache : str or os.PathLike, optional
        The cache folder (default :func:`cache_dir`).
    threads : int, optional
        Threads for batches (default :func:`default_threads`).
    functions : dict of str to casadi.Function, optional
        Functions already loaded and checked, by name (default: ``model.function(name)`` when
        a library is built).

    Raises
    ------
    CompileError
        The compiler fails on an eager function.
    """

    def __init__(self, model, cc: list[str], cache: str | os.PathLike | None = None, threads: int | None = None, functions=None):
        self._model = model
        self._given = dict(functions or {})
        self.name = model.name
        self._names = list(model.manifest["functions"])
        self._cc = cc
        self._cache = cache
        self._threads = threads or default_threads()
        self._libraries: dict[str, CompiledLibrary] = {}
        self._locks: dict[str, threading.Lock] = {}
        self._locks_lock = threading.Lock()
        for fname in EAGER:
            if fname in self._names:
                self.library(fname)

    def __repr__(self) -> str:
        return f"<compiled {self.name}: {len(self._libraries)} of {len(self._names)} functions built, {self.threads} threads>"

    @property
    def threads(self) -> int:
        """Threads for batches (setting it applies to every library)."""
        return self._threads

    @threads.setter
    def threads(self, value: int) -> None:
        self._threads = value
        for lib in list(self._libraries.values()):
            lib.threads = value

    @property
    def built(self) -> list[str]:
        """The functions whose library is loaded, sorted."""
        return sorted(self._libraries)

    def library(self, name: str) -> CompiledLibrary:
        """The library of function ``name``, built (or found in the cache) and loaded on first use.

        Parameters
        ----------
        name : str
            The function's name.

        Returns
        -------
        CompiledLibrary
            The loaded library holding that function.

        Raises
        ------
        CompileError
            The compiler fails.
        """
        lib = self._libraries.get(name)
        if lib is not None:
            return lib
        with self._locks_lock:
            lock = self._locks.setdefault(name, threading.Lock())
        with lock:
            lib = self._libraries.get(name)
            if lib is None:
                lib = self._libraries[name] = self._load(name)
        return lib

    def _load(self, name: str) -> CompiledLibrary:
        art = function_artifact(self._model, name, self._given.get(name))
        build = build_library(art, cache=self._cache, cc=self._cc, functions=[name])
        try:
            return CompiledLibrary(build, threads=self._threads)
        except (OSError, CompiledEvaluationError) as exc:
            if build.compiled_now:
                raise CompiledEvaluationError(f"{build.library}: freshly built but not loadable ({exc})") from None
            log.info("cached %s is not usable (%s); rebuilding", build.library, exc)
            shutil.rmtree(build.library.parent, ignore_errors=True)
            return CompiledLibrary(build_library(art, cache=self._cache, cc=self._cc, functions=[name]), threads=self._threads)

    def point(self, name: str) -> PointCall:
        """The one-case caller of function ``name`` (its library built on first use).

        Parameters
        ----------
        name : str
            The function's name.

        Returns
        -------
        PointCall
            The caller.
        """
        return self.library(name).point(name)

    def threads_for(self, rows: int) -> int:
        """Threads used for a batch: one per ``CASES_PER_THREAD`` cases, at most ``threads``.

        Parameters
        ----------
        rows : int
            Number of cases N.

        Returns
        -------
        int
            At least 1.
        """
        return max(1, min(self.threads, rows // CASES_PER_THREAD))

    def evaluate(self, name: str, inputs: dict[str, np.ndarray], rows: int) -> dict[str, np.ndarray]:
        """Evaluate function ``name`` for one case or a batch (its library built on first use).

        Parameters
        ----------
        name : str
            The function's name.
        inputs : dict of str to ndarray
            Each input as a (1 or rows, size) array, by name.
        rows : int
            Number of cases N.

        Returns
        -------
        dict of str to ndarray
            Each output as a (rows, r, c) array.
        """
        return self.library(name).evaluate(name, inputs, rows)


def compile_model(model, cache: str | os.PathLike | None = None, threads: int | None = None, functions=None) -> CompiledModel | None:
    """The compiled functions of a model, building the eager ones' libraries if needed.

    Parameters
    ----------
    model : Model
        A loaded :class:`impulsekit.model.Model` (or one loading: see ``functions``).
    cache : str or os.PathLike, optional
        The cache folder (default :func:`cache_dir`).
    threads : int, optional
        Threads for batches (default :func:`default_threads`).
    functions : dict of str to casadi.Function, optional
        Functions already loaded and checked, by name (default: ``model.function(name)``, which
        builds a model folder's function on first use).

    Returns
    -------
    CompiledModel or None
        None, with a logged warning, when there is no C compiler (the model then stays on
        casadi's virtual machine).

    Raises
    ------
    CompileError
        The compiler fails.
    """
    cc = find_compiler()
    if cc is None:
        want = os.environ.get("CC", "").strip()
        what = f"CC={want!r} is not an executable program" if want else "no C compiler (cc, gcc, clang) on the PATH"
        log.warning("%s: %s; evaluating in casadi's virtual machine instead of compiled C", model.name, what)
        return None
    c_identifier(model.name, "model")  # a model name no cache folder can carry is refused before anything is built
    return CompiledModel(model, cc, cache=cache, threads=threads, functions=functions)
