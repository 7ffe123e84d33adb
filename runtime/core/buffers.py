"""A casadi Function evaluated through its zero-copy buffer: numpy in, numpy out, no DM objects.

``casadi.Function.buffer()`` gives an evaluation object whose inputs and outputs are memory
the caller owns, and a trigger that evaluates in place. Converting numpy arrays to DM and
back, and the dictionaries of an ordinary call, cost about as much as a small evaluation;
through the buffer a call is a copy in, one trigger, a copy out.

:class:`BufferedFunction` is the one wrapper of the package around it. It holds one
preallocated array per input and per output (flat, the structural nonzeros in casadi's
column-major order) and evaluates in four ways:

- :meth:`BufferedFunction.__call__`: arrays or scalars in, flat arrays out (a copy); an
  input given as None is zeros, and the very read-only array of the previous call is not
  copied again;
- :meth:`BufferedFunction.floats`: flat Python floats in, a tuple of floats out (one
  ``struct`` pack and unpack: the cheapest call from Python);
- :meth:`BufferedFunction.arrays`: inputs by name, dense outputs by name;
- :meth:`BufferedFunction.call_into`: the buffer pointed at the caller's own arrays for one
  evaluation (a mapped function fed a batch in place).

:meth:`BufferedFunction.trigger` evaluates whatever :attr:`BufferedFunction.inputs` holds, for
callers that fill the inputs in place. Every method but ``trigger`` takes
:attr:`BufferedFunction.lock`, so a shared instance is safe across Python threads.
"""

from __future__ import annotations

import struct
import threading

import casadi as ca
import numpy as np

_ZEROS = object()
"""The input held is all zeros (given as None)."""


def _struct(sizes: list[int]) -> struct.Struct:
    # a slot of a zero-sized value is one double wide (casadi gets no empty buffer): skipped as pad bytes
    return struct.Struct("".join(f"{n}d" if n else "8x" for n in sizes))


class BufferedFunction:
    """A casadi Function evaluated through its zero-copy buffer: numpy in, numpy out.

    Every input and output is a flat float64 array of its structural nonzeros in casadi's
    column-major order (for a dense r x c matrix, its r * c entries column by column): the
    views :attr:`inputs` and :attr:`outputs` into two preallocated blocks. The numbers are
    those of an ordinary call of the function (the same evaluation, without conversions).

    Parameters
    ----------
    function : casadi.Function
        The function (any: a loaded one, a mapped one, an external one from a shared library).

    Attributes
    ----------
    function : casadi.Function
        The function.
    names_in : list of str
        Its input names.
    names_out : list of str
        Its output names.
    nnz_in : list of int
        The entries of each input.
    nnz_out : list of int
        The entries of each output.
    dense : bool
        Every input and output is dense (:meth:`__call__` of a sparse function is an
        ordinary casadi call).
    inputs : list of ndarray
        The flat views the buffer reads.
    outputs : list of ndarray
        The flat views the buffer writes.
    lock : threading.Lock
        Held by every evaluating method but :meth:`trigger`.

    Examples
    --------
    >>> import casadi as ca
    >>> from impulsekit.core.buffers import BufferedFunction
    >>> x = ca.SX.sym("x", 2)
    >>> f = BufferedFunction(ca.Function("f", [x], [2 * x, ca.sum1(x)], ["x"], ["y", "s"]))
    >>> [a.tolist() for a in f([1.0, 3.0])]
    [[2.0, 6.0], [4.0]]
    >>> f.floats(1.0, 3.0)
    (2.0, 6.0, 4.0)
    """

    def __init__(self, function: ca.Function):
        f = function
        self.function = f
        self.names_in = [f.name_in(i) for i in range(f.n_in())]
        self.names_out = [f.name_out(i) for i in range(f.n_out())]
        self.nnz_in = [f.nnz_in(i) for i in range(f.n_in())]
        self.nnz_out = [f.nnz_out(i) for i in range(f.n_out())]
        self.dense = all(f.sparsity_in(i).is_dense() for i in range(f.n_in())) and all(f.sparsity_out(i).is_dense() for i in range(f.n_out()))
        self.lock = threading.Lock()
        self._in, in_spans = self._block(self.nnz_in)
        self._out, self._out_spans = self._block(self.nnz_out)
        self.inputs = [self._in[a:b] for a, b in in_spans]
        self.outputs = [self._out[a:b] for a, b in self._out_spans]
        self._in_slots = [self._in[a : a + max(b - a, 1)] for a, b in in_spans]
        self._out_slots = [self._out[a : a + max(b - a, 1)] for a, b in self._out_spans]
        self._pack = _struct(self.nnz_in).pack_into
        self._unpack = _struct(self.nnz_out).unpack_from
        # dense positions of each output's nonzeros (None: dense already)
        self._find_out = [None if f.sparsity_out(i).is_dense() else np.asarray(f.sparsity_out(i).find()) for i in range(f.n_out())]
        self._find_in = [None if f.sparsity_in(i).is_dense() else np.asarray(f.sparsity_in(i).find()) for i in range(f.n_in())]
        self._held: list = [_ZEROS] * f.n_in()  # per input: the read-only array copied in last (its values cannot have changed), or zeros
        self._holding = True  # some entry of _held is not None
        self._buf, self._trigger = f.buffer()
        self._bind()
        self._stats = None

    @staticmethod
    def _block(sizes: list[int]) -> tuple[np.ndarray, list[tuple[int, int]]]:
        """One zeroed block holding every value in turn, each in a slot at least one double wide."""
        ends = np.cumsum([0] + [max(n, 1) for n in sizes]).tolist()
        return np.zeros(max(ends[-1], 1)), [(a, a + n) for a, n in zip(ends, sizes)]

    def _bind(self) -> None:
        for i, a in enumerate(self._in_slots):
            self._buf.set_arg(i, memoryview(a))
        for i, a in enumerate(self._out_slots):
            self._buf.set_res(i, memoryview(a))

    def trigger(self) -> None:
        """Evaluate with the values :attr:`inputs` hold now, into :attr:`outputs` (no copies, no lock).

        For callers that fill :attr:`inputs` in place; hold :attr:`lock` around the fill, the
        trigger and the read of :attr:`outputs` when the instance is shared between threads.
        """
        self._forget()
        self._run()

    def _forget(self) -> None:
        """The inputs were written otherwise than by :meth:`__call__`: nothing held is known any more."""
        if self._holding:
            self._held = [None] * len(self._held)
            self._holding = False

    def _run(self) -> None:
        self._stats = None
        self._trigger()

    def __call__(self, *args) -> list[np.ndarray]:
        """Evaluate with one argument per input.

        Parameters
        ----------
        *args : float, array_like or None
            Each input's entries (column-major), a scalar for a 1 x 1 input, or None for zeros.
            A read-only array without a base (it cannot change) given again is not copied again.

        Returns
        -------
        list of ndarray
            Every output's entries, flat, column-major (a copy, safe to keep).
        """
        if not self.dense:
            f = self.function
            res = f.call([ca.DM(*f.size_in(i)) if a is None else ca.DM(np.asarray(a, dtype=float).reshape(f.size_in(i), order="F"))
                          for i, a in enumerate(args)])
            self._stats = None
            return [np.asarray(r.full(), dtype=float).ravel(order="F") for r in res]
        held = self._held
        with self.lock:
            for i, a in enumerate(args):
                if (a is held[i]) if a is not None else (held[i] is _ZEROS):  # the very read-only array of the last call, or zeros again: in place
                    continue
                if a is None:
                    self.inputs[i][:] = 0.0
                    held[i] = _ZEROS
                else:
                    self.inputs[i][:] = a
                    held[i] = a if isinstance(a, np.ndarray) and not a.flags.writeable and a.base is None else None
            self._holding = True
            self._run()
            out = self._out.copy()
        return [out[a:b] for a, b in self._out_spans]

    def floats(self, *values: float) -> tuple[float, ...]:
        """Evaluate with every input entry as a Python float, in order: the cheapest call.

        Parameters
        ----------
        *values : float
            Every input's entries, inputs in order, each column-major (``sum(nnz_in)`` values).

        Returns
        -------
        tuple of float
            Every output's entries, outputs in order, each column-major.
        """
        with self.lock:
            self._pack(self._in, 0, *values)
            if self._holding:
                self._forget()
            self._stats = None
            self._trigger()
            return self._unpack(self._out, 0)

    def arrays(self, inputs: dict) -> dict[str, np.ndarray]:
        """Evaluate with the inputs by name, dense values in, dense matrices out.

        Parameters
        ----------
        inputs : dict of str to array_like
            Every input by name: its dense entries, column-major (any shape of that many values).

        Returns
        -------
        dict of str to ndarray
            Every output by name as an (rows, cols) array.
        """
        with self.lock:
            for i, name in enumerate(self.names_in):
                a = np.asarray(inputs[name], dtype=float).reshape(-1)
                self.inputs[i][:] = a if self._find_in[i] is None else a[self._find_in[i]]
            self.trigger()
            out = self._out.copy()
        f, res = self.function, {}
        for i, (name, (a, b)) in enumerate(zip(self.names_out, self._out_spans)):
            r, c = f.size_out(i)
            if self._find_out[i] is None:
                res[name] = out[a:b].reshape(c, r).T
            else:
                dense = np.zeros(r * c)
                dense[self._find_out[i]] = out[a:b]
                res[name] = dense.reshape(c, r).T
        return res

    def call_into(self, args: list[np.ndarray], results: list[np.ndarray]) -> None:
        """Evaluate once with the buffer pointed at the caller's arrays: no copy in or out.

        The buffer points back at its own arrays before this returns, so no pointer into the
        caller's memory outlives the call.

        Parameters
        ----------
        args : list of ndarray
            One C-contiguous float64 array per input, exactly its entries (column-major).
        results : list of ndarray
            One C-contiguous, writeable float64 array per output, exactly its entries, written in place.

        Raises
        ------
        ValueError
            An array of the wrong count, size, type or layout (casadi would read or write past it).
        """
        if len(args) != len(self.nnz_in) or len(results) != len(self.nnz_out):
            raise ValueError(f"{self.function.name()}: expected {len(self.nnz_in)} inputs and {len(self.nnz_out)} outputs, got {len(args)} and {len(results)}")
        for what, arrays, sizes in (("input", args, self.nnz_in), ("output", results, self.nnz_out)):
            for i, (a, n) in enumerate(zip(arrays, sizes)):
                if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous and a.size == n):
                    raise ValueError(f"{self.function.name()}: {what} {i}: expected a C-contiguous float64 array of {n} entries")
                if what == "output" and not a.flags.writeable:
                    raise ValueError(f"{self.function.name()}: output {i}: expected a writeable array")
        with self.lock:
            try:
                # a value without entries keeps its own one-double slot (casadi gets no empty buffer)
                for i, a in enumerate(args):
                    self._buf.set_arg(i, memoryview(a if a.size else self._in_slots[i]))
                for i, a in enumerate(results):
                    self._buf.set_res(i, memoryview(a if a.size else self._out_slots[i]))
                self._run()
            finally:
                self._bind()

    def stats(self) -> dict:
        """The statistics of the last evaluation (casadi's ``stats()``; for an nlpsol, IPOPT's status and iterations).

        Returns
        -------
        dict
            casadi's statistics.
        """
        if self._stats is None:
            self._stats = self._buf.stats() if self.dense else self.function.stats()
        return self._stats


def dm_to_array(d: ca.DM) -> np.ndarray:
    """A dense casadi column as a flat numpy array (``elements()`` is several times faster than ``full()``).

    Parameters
    ----------
    d : casadi.DM
        A dense column.

    Returns
    -------
    ndarray, shape (n,)
        Its entries.
    """
    return np.array(d.elements(), dtype=float)
