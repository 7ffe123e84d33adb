"""Read a serialized casadi function without letting it run anything: a whitelist parser.

A model folder's ``*.casadi`` files come from whoever supplies the folder, and so does the
manifest that hashes them. ``casadi.Function.deserialize`` would obey whatever the record
says: build a ``jit`` function (running the compiler named in its options, a shell command
with ``compiler='shell'``), ``dlopen`` the library of an ``external`` function, write the
``jit_binary`` it embeds to disk, or trust the work sizes it states. So the runtime never
calls it on a file from a folder. :func:`read_function` instead

1. decodes casadi's text serialization (each byte as two letters ``a``..``p``, low nibble
   first) and walks its structure field by field, as casadi 3.8's ``SerializingStream``
   writes an ``SXFunction`` (``FunctionInternal``, ``XFunction``, ``SXFunction`` bodies),
   refusing any other class, ``jit``, a non-empty option dictionary, an embedded or
   registered function, free variables, a function call node and any operation outside
   :data:`OPS` (the ones :mod:`impulsekit.modeling.sx.translate` writes), and any byte left over;
2. rebuilds the expression graph from the record's nodes with ``casadi.SX`` operations and
   makes the function itself with the options the project sets (:data:`FUNCTION_OPTIONS`);
3. serializes that function and requires the bytes to equal the file (the canonical form
   ``impulsekit derive`` writes), so nothing in the file is left unchecked.

Every refusal is an :class:`ArtifactError` of one line naming the file and the field.
"""

from __future__ import annotations

import functools
import struct
from dataclasses import dataclass, field

import casadi as ca

from impulsekit.core.errors import ArtifactError

FUNCTION_OPTIONS = {"cse": True}
"""The options of every function ``impulsekit derive`` writes (modeling/sx/functions.py)."""

_CHECK = 123456789012345
_PROTOCOL = 3
_VERSIONS = {"ProtoFunction": 2, "FunctionInternal": 9, "XFunction": 1, "SXFunction": 4}
_MAX_DIM = 1_000_000  # rows or columns of one input or output

_UNARY = (
    "NEG", "SQ", "TWICE", "INV", "SQRT", "SIN", "COS", "TAN", "ASIN", "ACOS", "ATAN",
    "SINH", "COSH", "TANH", "EXP", "LOG", "FABS", "SIGN", "FLOOR", "CEIL",
)  # fmt: skip
_BINARY = ("ADD", "SUB", "MUL", "DIV", "POW", "CONSTPOW", "ATAN2", "FMIN", "FMAX")
OPS: dict[int, tuple[str, int]] = {getattr(ca, f"OP_{n}"): (n, 1) for n in _UNARY}
OPS.update({getattr(ca, f"OP_{n}"): (n, 2) for n in _BINARY})
"""The SX operations accepted in a model folder, by casadi op code: (name, number of operands).
Everything :mod:`impulsekit.modeling.sx.translate` emits and casadi's simplifications of it."""

_LEAF_CONST = {"0": 0.0, "1": 1.0, "m": -1.0, "n": float("nan"), "F": float("inf"), "f": float("-inf")}


class _Refused(Exception):
    """A problem at one field of the record (turned into one ArtifactError line)."""


class _Reader:
    """Casadi's ``DeserializingStream`` over decoded bytes, reading nothing it does not expect."""

    def __init__(self, data: bytes):
        self.b = data
        self.size = len(data)
        self.pos = 0
        self.debug = False  # casadi's debug mode: every field preceded by its name and type tag
        self.nodes: list[tuple[str, object]] = []  # shared objects in casadi's order: (kind, value)
        self.field = "header"

    # -- primitives
    def take(self, n: int) -> bytes:
        pos = self.pos
        if n < 0 or pos + n > self.size:
            raise _Refused("the record ends early")
        self.pos = pos + n
        return self.b[pos : pos + n]

    def tag(self, t: bytes) -> None:
        if self.debug and self.take(1) != t:
            raise _Refused(f"expected type tag {t.decode()}")

    def name(self, descr: str) -> None:
        self.field = descr
        if self.debug and self.string() != descr:
            raise _Refused("field out of order")

    def i32(self) -> int:
        self.tag(b"i")
        return struct.unpack("<i", self.take(4))[0]

    def i64(self) -> int:
        self.tag(b"J")
        return struct.unpack("<q", self.take(8))[0]

    def u64(self) -> int:
        self.tag(b"K")
        return struct.unpack("<Q", self.take(8))[0]

    def double(self) -> float:
        self.tag(b"d")
        return struct.unpack("<d", self.take(8))[0]

    def boolean(self) -> bool:
        self.tag(b"b")
        v = self.take(1)[0]
        if v > 1:
            raise _Refused(f"expected a bool, got byte {v}")
        return bool(v)

    def string(self) -> str:
        self.tag(b"s")
        n = self.i32()
        try:
            return self.take(n).decode("utf-8")
        except UnicodeDecodeError:
            raise _Refused("a string that is not UTF-8") from None

    def count(self, tag: bytes = b"V") -> int:
        self.tag(tag)
        n = self.i64()
        if n < 0 or n > len(self.b) - self.pos:  # every element takes at least one byte
            raise _Refused(f"a length of {n}")
        return n

    def get(self, kind: str, descr: str, read):
        if self.debug:
            self.name(descr)
        else:
            self.field = descr
        return read()

    # -- shared objects
    def shared(self, kind: str, define):
        flag = self.get("char", "Shared::flag", lambda: self.take(1))
        if flag == b"r":
            k = self.get("ref", "Shared::reference", self.i64)
            if not 0 <= k < len(self.nodes) or self.nodes[k][0] != kind:
                raise _Refused(f"a reference to node {k}, which is not a {kind}")
            return self.nodes[k][1]
        if flag != b"d":
            raise _Refused(f"shared-object flag {flag!r}")
        value = define()
        self.nodes.append((kind, value))
        return value

    def sparsity(self) -> ca.Sparsity:
        self.tag(b"S")
        return self.shared("sparsity", self._define_sparsity)

    def _define_sparsity(self) -> ca.Sparsity:
        self.name("SparsityInternal::compressed")
        v = [self.i64() for _ in range(self.count())]
        if not v:
            raise _Refused("a null sparsity")
        nrow, ncol = v[0], v[1] if len(v) > 1 else -1
        if not (0 <= nrow <= _MAX_DIM and 0 <= ncol <= _MAX_DIM):
            raise _Refused(f"a sparsity of {nrow} x {ncol}")
        if len(v) == 3 and v[2] == 1:  # casadi's short form of a dense pattern
            return ca.Sparsity.dense(nrow, ncol)
        colind = v[2 : 3 + ncol]
        if len(colind) != ncol + 1 or len(v) != 3 + ncol + colind[-1]:
            raise _Refused("a sparsity pattern of the wrong length")
        try:
            return ca.Sparsity(nrow, ncol, colind, v[3 + ncol :])
        except RuntimeError as exc:
            raise _Refused(f"an invalid sparsity pattern ({str(exc).splitlines()[0]})") from None

    def null_function(self) -> None:
        """A Function field: only the null function is accepted (nothing embedded)."""
        self.tag(b"F")
        self.shared("null function", self._define_null_function)

    def _define_null_function(self) -> None:
        if not self.get("bool", "Function::null", self.boolean):
            raise _Refused("embeds a function; a model folder holds none")

    def empty_dict(self) -> None:
        if self.count(b"D") != 0:
            raise _Refused("holds options; the project writes none")

    # -- SX expression graph
    def sx(self) -> ca.SX:
        """One SXElem (tag E, shared), its operands read iteratively (graphs can be deep)."""
        stack: list[list] = []  # [op, arity, operands]
        dep = None
        while True:
            if dep is not None:
                self.name(dep)
            self.tag(b"E")
            value = self._sx_start(stack)
            while value is not None:
                if not stack:
                    return value
                frame = stack[-1]
                frame[2].append(value)
                if len(frame[2]) < frame[1]:
                    value = None
                    dep = "UnarySX::dep1"
                    break
                stack.pop()
                op, arity, args = frame
                value = ca.SX.unary(op, args[0]) if arity == 1 else ca.SX.binary(op, args[0], args[1])
                self.nodes.append(("sx", value))
            else:
                dep = "UnarySX::dep0" if stack[-1][1] == 2 else "UnarySX::dep"

    def _sx_start(self, stack: list) -> ca.SX | None:
        """Begin one element: a reference or a leaf is complete (returned); an operation is pushed."""
        self.name("Shared::flag")
        flag = self.take(1)
        if flag == b"r":
            k = self.get("ref", "Shared::reference", self.i64)
            if not 0 <= k < len(self.nodes) or self.nodes[k][0] != "sx":
                raise _Refused(f"a reference to node {k}, which is not an expression")
            return self.nodes[k][1]
        if flag != b"d":
            raise _Refused(f"shared-object flag {flag!r}")
        op = self.get("int", "SXNode::op", self.i64)
        if op == ca.OP_PARAMETER:
            value = ca.SX.sym(self.get("str", "SymbolicSX::name", self.string))
        elif op == ca.OP_CONST:
            value = self._constant()
        elif op in OPS:
            stack.append([op, OPS[op][1], []])
            return None
        else:
            raise _Refused(f"operation {op} ({_op_name(op)}), which the project never writes")
        self.nodes.append(("sx", value))
        return value

    def _constant(self) -> ca.SX:
        t = self.get("char", "ConstantSX::type", lambda: self.take(1)).decode("latin-1")
        if t in _LEAF_CONST:
            return ca.SX(_LEAF_CONST[t])
        if t == "r":
            return ca.SX(self.get("double", "ConstantSX::value", self.double))
        if t == "i":
            return ca.SX(self.get("int", "ConstantSX::value", self.i32))
        raise _Refused(f"constant type {t!r}")

    def matrix(self) -> ca.SX:
        sp = self.get("sparsity", "Matrix::sparsity", self.sparsity)
        self.name("Matrix::nonzeros")
        nz = [self.sx() for _ in range(self.count())]
        if len(nz) != sp.nnz():
            raise _Refused(f"{len(nz)} nonzeros for a pattern of {sp.nnz()}")
        return ca.SX(sp, ca.vertcat(*nz)) if nz else ca.SX(sp)

    def version(self, cls: str) -> None:
        got = self.get("int", f"{cls}::serialization::version", self.i32)
        if got != _VERSIONS[cls]:
            raise _Refused(f"version {got}, expected {_VERSIONS[cls]} (casadi {ca.__version__})")


def _op_name(op: int) -> str:
    names = [n for n in dir(ca) if n.startswith("OP_") and getattr(ca, n) == op]
    return names[0] if names else "unknown"


_HEX = bytes.maketrans(b"abcdefghijklmnop", b"0123456789abcdef")


def decode(text: str) -> bytes:
    """Casadi's text serialization to bytes: two letters ``a``..``p`` per byte, low nibble first.

    Parameters
    ----------
    text : str
        The content of a ``*.casadi`` file.

    Returns
    -------
    bytes
        The binary serialization.

    Raises
    ------
    _Refused
        ``text`` is not letters ``a`` to ``p`` in pairs (turned into an ``ArtifactError`` by
        :func:`read_function`).
    """
    raw = text.encode("ascii", errors="replace")
    if len(raw) % 2 or raw.translate(None, b"abcdefghijklmnop"):
        raise _Refused("not casadi's text serialization (letters a to p, in pairs)")
    digits = bytearray(raw.translate(_HEX))
    digits[0::2], digits[1::2] = digits[1::2], digits[0::2]  # high nibble first, as fromhex reads
    return bytes.fromhex(digits.decode("ascii"))


def _function_internal(r: _Reader) -> tuple[list[str], list[str], list[tuple[int, int]], list[tuple[int, int]]]:
    """The FunctionInternal body (casadi 3.8): everything must be the defaults the project writes."""
    r.version("FunctionInternal")
    for descr in ("is_diff_in", "is_diff_out"):
        r.name(f"FunctionInternal::{descr}")
        [r.boolean() for _ in range(r.count())]
    shapes = []
    for descr in ("sp_in", "sp_out"):
        r.name(f"FunctionInternal::{descr}")
        shapes.append([r.sparsity().shape for _ in range(r.count())])
    names = []
    for descr in ("name_in", "name_out"):
        r.name(f"FunctionInternal::{descr}")
        names.append([r.string() for _ in range(r.count())])
    if r.get("bool", "FunctionInternal::jit", r.boolean):
        raise _Refused("jit is on; the project never writes jit functions")
    r.get("bool", "FunctionInternal::jit_cleanup", r.boolean)
    if r.get("str", "FunctionInternal::jit_serialize", r.string) != "source":
        raise _Refused("names a compiled library; the project writes none")
    r.get("bool", "FunctionInternal::jit_temp_suffix", r.boolean)
    r.get("str", "FunctionInternal::jit_base_name", r.string)
    for descr in ("jit_options", "codegen_options"):
        r.name(f"FunctionInternal::{descr}")
        r.empty_dict()
    r.get("str", "FunctionInternal::compiler_plugin", r.string)
    r.get("bool", "FunctionInternal::has_refcount", r.boolean)
    r.name("FunctionInternal::cache_init")
    r.empty_dict()
    r.name("FunctionInternal::derivative_of")
    r.null_function()
    r.get("double", "FunctionInternal::jac_penalty", r.double)
    for descr in ("forward", "reverse", "jacobian", "fd", "forward_op", "reverse_op", "jacobian_op", "fd_op"):
        r.get("bool", f"FunctionInternal::enable_{descr}", r.boolean)
    r.get("double", "FunctionInternal::ad_weight", r.double)
    r.get("double", "FunctionInternal::ad_weight_sp", r.double)
    r.get("bool", "FunctionInternal::always_inline", r.boolean)
    r.get("bool", "FunctionInternal::never_inline", r.boolean)
    r.get("int", "FunctionInternal::max_num_dir", r.i64)
    r.get("bool", "FunctionInternal::inputs_check", r.boolean)
    r.get("double", "FunctionInternal::fd_step", r.double)
    r.get("str", "FunctionInternal::fd_method", r.string)
    for descr in ("print_in", "print_out", "print_canonical"):
        r.get("bool", f"FunctionInternal::{descr}", r.boolean)
    r.get("int", "FunctionInternal::max_io", r.i64)
    if r.get("bool", "FunctionInternal::dump_in", r.boolean) or r.get("bool", "FunctionInternal::dump_out", r.boolean):
        raise _Refused("dumps to files; the project writes no such function")
    r.get("str", "FunctionInternal::dump_dir", r.string)
    r.get("str", "FunctionInternal::dump_format", r.string)
    for descr in ("forward_options", "reverse_options", "jacobian_options", "der_options"):
        r.name(f"FunctionInternal::{descr}")
        r.empty_dict()
    r.name("FunctionInternal::custom_jacobian")
    r.null_function()
    r.name("FunctionInternal::registered_functions")
    if r.count() != 0:
        raise _Refused("registers functions; the project writes none")
    for descr in ("arg_per", "res_per", "iw_per", "w_per", "arg_tmp", "res_tmp", "iw_tmp", "w_tmp"):
        r.get("size", f"FunctionInternal::sz_{descr}", r.u64)
    return names[0], names[1], shapes[0], shapes[1]


def _sx_function(r: _Reader) -> list[ca.SX]:
    """The SXFunction body up to the outputs; the algorithm itself is not trusted (rebuilt)."""
    r.version("SXFunction")
    n_instr = r.get("size", "SXFunction::n_instr", r.u64)
    r.get("size", "SXFunction::worksize", r.u64)
    r.name("SXFunction::free_vars")
    if r.count() != 0:
        raise _Refused("has free variables")
    for descr in ("operations", "constants"):
        r.name(f"SXFunction::{descr}")
        [r.sx() for _ in range(r.count())]
    r.name("SXFunction::default_in")
    [r.double() for _ in range(r.count())]
    for descr in ("arg", "res", "iw", "w", "arg", "res"):
        r.get("size", f"SXFunction::call_sz_{descr}", r.u64)
    if r.get("size", "SXFunction::call_el_size", r.u64) != 0:
        raise _Refused("calls other functions; the project writes no function calls")
    r.name("SXFunction::copy_elision")
    [r.boolean() for _ in range(r.count())]
    if n_instr > (len(r.b) - r.pos) // 16:
        raise _Refused(f"{n_instr} instructions in a record too short for them")
    if not r.debug:
        r.take(16 * n_instr)  # (op, i0, i1, i2) as int32 each: not trusted, the function is rebuilt
    for _ in range(n_instr if r.debug else 0):
        for descr in ("op", "i0", "i1", "i2"):
            r.get("int", f"SXFunction::ScalarAtomic::{descr}", r.i32)
    for descr in ("live_variables", "print_instructions", "dump_trace"):
        r.get("bool", f"SXFunction::{descr}", r.boolean)
    r.name("XFunction::out")
    return [r.matrix() for _ in range(r.count())]


def parse(text: str) -> tuple[str, list[ca.SX], list[ca.SX], list[str], list[str]]:
    """The checked record of one serialized SXFunction: name, inputs, outputs, input and output names.

    Parameters
    ----------
    text : str
        The content of a ``*.casadi`` file.

    Returns
    -------
    name : str
        The function's name.
    inputs : list of casadi.SX
        The symbolic inputs.
    outputs : list of casadi.SX
        The output expressions.
    name_in : list of str
        The input names.
    name_out : list of str
        The output names.

    Raises
    ------
    _Refused
        On anything the project does not write; the message starts with the field being read
        (``reader.field``).
    """
    r = _Reader(decode(text))
    try:
        return _parse(r)
    except _Refused as exc:
        raise _Refused(f"{r.field}: {exc}") from None


def _header(r: _Reader) -> Header:
    """Everything before the SXFunction body: the record's class, options, name and signature."""
    if struct.unpack("<q", r.take(8))[0] != _CHECK:
        raise _Refused("not a casadi serialization (sanity value)")
    if struct.unpack("<q", r.take(8))[0] != _PROTOCOL:
        raise _Refused(f"serialization protocol other than {_PROTOCOL}")
    flag = r.take(1)[0]
    if flag > 1:
        raise _Refused("debug flag is not a bool")
    r.debug = bool(flag)
    if r.get("bool", "Function::null", r.boolean):
        raise _Refused("a null function")
    kind = r.get("str", "FunctionInternal::base_function", r.string)
    if kind != "SXFunction":
        raise _Refused(f"a casadi {kind}; a model folder holds only SXFunctions")
    r.version("ProtoFunction")
    name = r.get("str", "ProtoFunction::name", r.string)
    flags = tuple(r.get("bool", f"ProtoFunction::{descr}", r.boolean) for descr in _PROTO_FLAGS)
    name_in, name_out, shape_in, shape_out = _function_internal(r)
    r.version("XFunction")
    r.name("XFunction::in")
    inputs = [r.matrix() for _ in range(r.count())]
    return Header(name, tuple(name_in), tuple(name_out), tuple(shape_in), tuple(shape_out), flags, inputs)


def _parse(r: _Reader):
    h = _header(r)
    outputs = _sx_function(r)
    if r.pos != len(r.b):
        raise _Refused(f"{len(r.b) - r.pos} bytes after the function")
    return h.name, h.inputs, outputs, list(h.name_in), list(h.name_out)


_PROTO_FLAGS = ("verbose", "print_time", "record_time", "regularity_check", "error_on_fail")


@dataclass(frozen=True)
class Header:
    """The head of a serialized SXFunction, everything before its expression graph (:func:`read_header`).

    Parameters
    ----------
    name : str
        The function's name.
    name_in, name_out : tuple of str
        Its input and output names, in order.
    shape_in, shape_out : tuple of (int, int)
        Their shapes (rows, columns).
    flags : tuple of bool
        ``ProtoFunction``'s verbose, print_time, record_time, regularity_check, error_on_fail.
    inputs : list of casadi.SX
        The symbolic inputs.
    """

    name: str
    name_in: tuple[str, ...]
    name_out: tuple[str, ...]
    shape_in: tuple[tuple[int, int], ...]
    shape_out: tuple[tuple[int, int], ...]
    flags: tuple[bool, ...]
    inputs: list = field(repr=False, compare=False)


@functools.cache
def _canonical_flags() -> tuple[bool, ...]:
    """ProtoFunction's flags in a function made with :data:`FUNCTION_OPTIONS` (what derive writes)."""
    x = ca.SX.sym("x")
    return _header(_Reader(decode(ca.Function("f", [x], [x], FUNCTION_OPTIONS).serialize()))).flags


_Q = struct.Struct("<q").unpack_from
_I = struct.Struct("<i").unpack_from


def _scan_operations(r: _Reader) -> None:
    """Walk the SXFunction's operations (its expression graph) without building it: every operation whitelisted.

    A flat pass over the nodes (a reference, a symbol, a constant or an operation and its
    operands), an order of magnitude cheaper than :meth:`_Reader.sx`, which rebuilds them; what
    it lets through is read again by :func:`read_function` on first use.
    """
    r.version("SXFunction")
    r.get("size", "SXFunction::n_instr", r.u64)
    r.get("size", "SXFunction::worksize", r.u64)
    r.name("SXFunction::free_vars")
    if r.count() != 0:
        raise _Refused("has free variables")
    r.name("SXFunction::operations")
    pending = r.count()
    b, pos, arity, leaves = r.b, r.pos, _ARITY.get, _LEAF_TYPES
    r.field = "SXNode::op"
    try:
        while pending:
            flag = b[pos]
            if flag == 0x72:  # b"r": a reference to a node already read
                pos += 9
                pending -= 1
                continue
            if flag != 0x64:  # b"d": a node defined here
                raise _Refused(f"shared-object flag {bytes([flag])!r}")
            op = _Q(b, pos + 1)[0]
            pos += 9
            k = arity(op)
            if k is not None:  # an operation: its k operands follow
                pending += k - 1
                continue
            pending -= 1
            if op == ca.OP_PARAMETER:
                n = _I(b, pos)[0]
                if n < 0:
                    raise _Refused(f"a string of length {n}")
                pos += 4 + n
            elif op == ca.OP_CONST:
                t = b[pos]
                if t not in leaves:
                    raise _Refused(f"constant type {bytes([t])!r}")
                pos += 1 + leaves[t]
            else:
                raise _Refused(f"operation {op} ({_op_name(op)}), which the project never writes")
    except (IndexError, struct.error):
        raise _Refused("the record ends early") from None
    if pos > len(b):
        raise _Refused("the record ends early")
    r.pos = pos


_ARITY = {op: k for op, (_, k) in OPS.items()}
_LEAF_TYPES = {ord(t): 0 for t in _LEAF_CONST} | {ord("r"): 8, ord("i"): 4}  # a constant's type and its value's bytes


def read_header(text: str, source: str) -> Header:
    """The checked head of one serialized SXFunction and its operations whitelisted, without building it.

    What :func:`read_function` checks before rebuilding the function: an ``SXFunction`` in
    casadi's plain (not debug) serialization, without ``jit``, options or embedded functions,
    with the project's flags, no free variables and every operation of its graph in
    :data:`OPS`. An order of magnitude cheaper than :func:`read_function`, so that a model
    folder's every file is checked at load while each function is built on first use (which
    also requires its rebuilt serialization to equal the file).

    Parameters
    ----------
    text : str
        The content of a ``*.casadi`` file.
    source : str
        The file's path, for messages.

    Returns
    -------
    Header
        The function's name, argument names and shapes.

    Raises
    ------
    ArtifactError
        One line naming ``source`` and the field, as :func:`read_function`.
    """
    r = _Reader(b"")
    try:
        r = _Reader(decode(text))
        h = _header(r)
        if r.debug:
            raise _Refused("casadi's debug serialization; not the form impulsekit derive writes (re-derive the model)")
        if h.flags != _canonical_flags():
            bad = next(d for d, a, c in zip(_PROTO_FLAGS, h.flags, _canonical_flags()) if a != c)
            r.field = f"ProtoFunction::{bad}"
            raise _Refused(f"{h.flags[_PROTO_FLAGS.index(bad)]}: not the form impulsekit derive writes (it sets no such option)")
        _scan_operations(r)
        return h
    except _Refused as exc:
        raise ArtifactError(f"{source}: refused: {r.field}: {exc}") from None


def read_function(text: str, source: str) -> ca.Function:
    """The SXFunction serialized in ``text``, rebuilt without casadi's deserializer.

    Parameters
    ----------
    text : str
        The content of a ``*.casadi`` file (casadi's text serialization of an ``SXFunction``).
    source : str
        The file's path, for messages.

    Returns
    -------
    casadi.Function
        An ``SXFunction`` built from the record's expression graph with :data:`FUNCTION_OPTIONS`;
        its serialization equals ``text``.

    Raises
    ------
    ArtifactError
        One line naming ``source`` and the field, when the record is anything but an SXFunction
        of whitelisted operations with the project's options (``jit``, ``external``, ``Map``,
        ``MXFunction``, function calls, embedded functions, unknown bytes), or is damaged.
    """
    try:
        name, inputs, outputs, name_in, name_out = parse(text)
    except _Refused as exc:
        raise ArtifactError(f"{source}: refused: {exc}") from None
    try:
        f = ca.Function(name, inputs, outputs, name_in, name_out, FUNCTION_OPTIONS)
    except RuntimeError as exc:
        raise ArtifactError(f"{source}: not a valid function ({str(exc).strip().splitlines()[-1]})") from None
    if f.serialize() != text:
        raise ArtifactError(
            f"{source}: refused: the record is not in the form impulsekit derive writes (casadi {ca.__version__}); "
            "re-derive the model with impulsekit derive"
        )
    return f
