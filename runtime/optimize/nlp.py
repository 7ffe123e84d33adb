"""Casadi functions evaluated through their zero-copy buffers: numpy in, numpy out (:class:`_Buffered`).

Every evaluation of the posture problem (:class:`~impulsekit.optimize.problem.Problem`: IPOPT,
the post-processing, the mapped projection and descent) goes through one.
"""

from __future__ import annotations

import threading

import casadi as ca
import numpy as np

_ZEROS = object()
"""_Buffered: the input held is all zeros (given as None)."""


class _Buffered:
    """A casadi Function evaluated through its zero-copy buffer: numpy in, numpy out.

    The inputs are copied into preallocated arrays, one trigger evaluates, the outputs are
    copied out as flat column-major arrays: no DM objects, dictionaries or conversions per call
    (each costs about as much as a small evaluation). Functions with a sparse input or output are
    called the ordinary way. A lock makes a shared instance safe across threads; ``stats()``
    are the statistics of the last evaluation (for an nlpsol: IPOPT's return status, iterations).
    """

    def __init__(self, f: ca.Function):
        self.f = f
        self.n_in = [f.nnz_in(i) for i in range(f.n_in())]
        self.n_out = [f.nnz_out(i) for i in range(f.n_out())]
        self.dense = all(f.sparsity_in(i).is_dense() for i in range(f.n_in())) and all(f.sparsity_out(i).is_dense() for i in range(f.n_out()))
        self._lock = threading.Lock()
        self._held: list = [_ZEROS] * f.n_in()  # per input: the read-only array copied in last (its values cannot have changed), or zeros
        if self.dense:
            self._ins = [np.zeros(max(n, 1)) for n in self.n_in]
            # every output in one array: one copy per call, then a view per output
            ends = np.cumsum([0] + [max(n, 1) for n in self.n_out]).tolist()
            self._out = np.zeros(ends[-1])
            self._spans = [(a, a + n) for a, n in zip(ends, self.n_out)]
            self._buf, self._trigger = f.buffer()
            for i, a in enumerate(self._ins):
                self._buf.set_arg(i, memoryview(a))
            for i, (a, b) in enumerate(zip(ends, ends[1:])):
                self._buf.set_res(i, memoryview(self._out[a:b]))
        self._stats = None

    def __call__(self, *args) -> list[np.ndarray]:
        """Evaluate; each argument a scalar or an array of the input's entries (column-major), or None for zeros.

        Returns
        -------
        list of ndarray
            Every output's entries, flat, column-major.
        """
        if not self.dense:
            res = self.f.call([ca.DM(*self.f.size_in(i)) if a is None else ca.DM(np.asarray(a, dtype=float).reshape(self.f.size_in(i), order="F"))
                               for i, a in enumerate(args)])
            self._stats = None
            return [np.asarray(r.full(), dtype=float).ravel(order="F") for r in res]
        held = self._held
        with self._lock:
            for i, a in enumerate(args):
                if (a is held[i]) if a is not None else (held[i] is _ZEROS):  # the very read-only array of the last call, or zeros again: in place
                    continue
                if a is None:
                    self._ins[i][:] = 0.0
                    held[i] = _ZEROS
                else:
                    self._ins[i][: self.n_in[i]] = a
                    held[i] = a if isinstance(a, np.ndarray) and not a.flags.writeable and a.base is None else None
            self._trigger()
            self._stats = None
            out = self._out.copy()
        return [out[a:b] for a, b in self._spans]

    def stats(self) -> dict:
        """The statistics of the last evaluation (casadi's ``stats()``)."""
        if self._stats is None:
            self._stats = self._buf.stats() if self.dense else self.f.stats()
        return self._stats
