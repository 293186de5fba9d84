"""Forced response: the node system solved at many frequencies.

One block elimination of ``K(omega)`` per frequency, vectorised over chunks
of frequencies (:class:`~pipefsi.solve.nodal.Factorisation`); chains, trees
and networks with loops take the same path.  Every solution is checked by
its residual ``|K x - b| / (|K| |x| + |b|)``; a frequency where a block
pivot was too close to singular for the elimination without pivoting
across blocks (a sub-network's clamped resonance falling on the frequency)
is solved again by a sparse LU with partial pivoting.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np
import scipy.sparse.linalg as spl

from ..errors import SolverError
from .nodal import NodalSystem

__all__ = ["iter_states", "solve_states", "log_determinant", "chunk_size",
           "factorisation_chunk_size"]

#: memory budget of one chunk's factorisation [bytes]
_CHUNK_BYTES = 256 * 2 ** 20
#: residual above which a frequency is solved again with pivoting
_RESIDUAL_TOL = 1e-11


def factorisation_chunk_size(system: NodalSystem) -> int:
    """Frequencies per chunk of a NumPy :class:`~pipefsi.solve.nodal.Factorisation`
    (it keeps every pivot of the chunk) within :data:`_CHUNK_BYTES`."""
    per = 0
    bs = [u.size for u in system.block_unknowns]
    deg = np.zeros(system.n_blocks)
    for i, j in system._pairs:
        if i != j:
            deg[i] += bs[j]
    for b, d in zip(bs, deg):
        per += 16 * (b * b + 3 * b * d + 2 * b)
    return int(np.clip(_CHUNK_BYTES // max(per, 1), 1, 256))


def chunk_size(system: NodalSystem, n_rhs: int = 4) -> int:
    """Frequencies per chunk of the compiled path: its source values and
    right-hand sides (and solutions) stay within :data:`_CHUNK_BYTES`."""
    plan = system.elimination_plan
    n_src = plan.scatter_src.max() + 1 if plan.scatter_src.size else 1
    per = 16 * (int(n_src) + 3 * system.size * max(n_rhs, 1))
    return int(np.clip(_CHUNK_BYTES // max(per, 1), 1, 512))


def iter_states(system: NodalSystem, omega: np.ndarray,
                rhs: Callable[[np.ndarray], np.ndarray],
                progress: Callable[[int, int], None] | None = None, *,
                reuse: bool = False) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Scaled solutions of ``K x = b`` chunk by chunk.

    Each chunk is assembled, factorised and solved frequency by frequency by
    the compiled block elimination (:func:`pipefsi.solve.kernel.solve_chunk`);
    a frequency whose residual exceeds :data:`_RESIDUAL_TOL` is solved again
    by a sparse LU with partial pivoting.

    Parameters
    ----------
    system : NodalSystem
    omega : (n,) array
        Angular frequencies [rad/s] (complex allowed).
    rhs : callable
        ``rhs(omega_chunk) -> (m, size)`` or ``(m, size, k)`` right-hand sides.
    progress : callable, optional
        ``progress(done, total)`` after each chunk.
    reuse : bool, optional
        Yield every chunk's solutions in one buffer, overwritten by the
        next chunk (from :mod:`pipefsi.solve.buffers`, as the chunks' work
        arrays always are): for a caller that takes what it needs from
        each chunk before asking for the next.  False (the default): a new
        array per chunk.

    Yields
    ------
    idx : (m,) int
        Positions in ``omega`` of the chunk.
    x : (m, size) or (m, size, k) complex
        Scaled solutions (:meth:`NodalSystem.station_states` converts them).
    """
    from . import buffers
    from .kernel import LDLWorkspace, solve_chunk
    omega = np.atleast_1d(np.asarray(omega, dtype=complex))
    n = omega.shape[0]
    plan = system.elimination_plan
    step = min(chunk_size(system), max(n, 1))
    work = None
    vbuf = buffers.take((step, system.n_sources))
    xbuf = None
    try:
        for a in range(0, n, step):
            idx = np.arange(a, min(n, a + step))
            w = omega[idx]
            b = np.asarray(rhs(w), dtype=complex)
            vec = b.ndim == 2
            b3 = b[:, :, None] if vec else b
            vals = system.source_values(w, out=vbuf[:idx.size])
            if work is None and plan.ldl is not None:
                work = LDLWorkspace(plan, vals.shape[1], b3.shape[2])     # for every chunk
            if reuse and xbuf is None:
                xbuf = buffers.take((step,) + b3.shape[1:])
            x, res = solve_chunk(plan, vals, b3, workspace=work,
                                 out=xbuf[:idx.size] if reuse else None)
            if vec:
                x = x[:, :, 0]
            for i in np.flatnonzero(~(res <= _RESIDUAL_TOL)):
                x[i] = _pivoted_solve(system, w[i], b[i])
            if progress is not None:
                progress(int(idx[-1]) + 1, n)
            yield idx, x
    finally:
        buffers.give(vbuf)
        if xbuf is not None:
            buffers.give(xbuf)
        if work is not None:
            work.release()


def _pivoted_solve(system: NodalSystem, w: complex, b: np.ndarray) -> np.ndarray:
    try:
        lu = spl.splu(system.matrix(w))
    except RuntimeError:
        raise SolverError(f"the system is singular at {w.real / (2 * np.pi):.6g} Hz "
                          "(a natural frequency of an undamped model)") from None
    x = lu.solve(b)
    if not np.all(np.isfinite(x)):
        raise SolverError(f"the system is singular at {w.real / (2 * np.pi):.6g} Hz")
    return x


def solve_states(system: NodalSystem, omega: np.ndarray, rhs,
                 progress: Callable[[int, int], None] | None = None) -> np.ndarray:
    """All scaled solutions at once, ``(n, size)`` or ``(n, size, k)`` (see :func:`iter_states`)."""
    omega = np.atleast_1d(np.asarray(omega, dtype=complex))
    out = None
    for idx, x in iter_states(system, omega, rhs, progress, reuse=True):
        if out is None:
            out = np.empty((omega.shape[0],) + x.shape[1:], dtype=complex)
        out[idx] = x
    return out


def log_determinant(system: NodalSystem, omega: np.ndarray) -> np.ndarray:
    """``log det G`` up to a constant at many (complex) frequencies, shape ``(n,)``.

    ``log det K + sum_e log D_e`` (the imaginary part modulo ``2 pi``), from
    the compiled block elimination.
    """
    from .kernel import solve_chunk
    omega = np.atleast_1d(np.asarray(omega, dtype=complex))
    step = chunk_size(system, 0)
    out = []
    for a in range(0, omega.shape[0], step):
        w = omega[a:a + step]
        vals, ld_seg = system.source_values(w, logdet=True)
        none = np.zeros((w.shape[0], system.size, 0), dtype=complex)
        out.append(solve_chunk(system.elimination_plan, vals, none, logdet=True,
                               pivoting=True)[2] + ld_seg)
    return np.concatenate(out) if out else np.zeros(0, dtype=complex)
