"""Work arrays kept between solves: a small pool of uninitialised buffers.

A forced response allocates a few arrays per chunk of frequencies (the
source values, the solutions) of a few hundred kilobytes to a few
megabytes.  Freed, the allocator gives such memory back to the system and
takes it again on the next call, page by page: on the benchmark's
10-element chain that cost about 1 us per frequency point, a sixth of the
solve, in page faults alone.  :func:`take` hands out a buffer that an
earlier call gave back (:func:`give`) when one is large enough; at most
:data:`POOL_BYTES` are kept, and an array larger than a quarter of that is
never pooled (a large network's chunks amortise their allocation).

Every buffer starts on an :data:`ALIGN`-byte boundary (malloc gives 16):
a row of eight doubles of the LDL^T lanes is then one cache line.

A buffer is owned by whoever took it until it is given back: two users
never share one, whatever the threads or nested generators.
"""

from __future__ import annotations

import threading
import weakref

import numpy as np

__all__ = ["ALIGN", "POOL_BYTES", "take", "give", "clear"]

#: bytes of free buffers kept between calls
POOL_BYTES = 32 * 2 ** 20
#: alignment of every buffer [bytes]: one cache line, and one AVX-512
#: vector of 8 doubles (a lane array's rows are 8 doubles; rows that
#: straddled two cache lines cost a sixth of a forced response's time)
ALIGN = 64

_LOCK = threading.Lock()
_FREE: list[np.ndarray] = []          # raw 1-D uint8 buffers
_OUT: "weakref.WeakValueDictionary[int, np.ndarray]" = weakref.WeakValueDictionary()


def take(shape, dtype=complex) -> np.ndarray:
    """An uninitialised array of ``shape`` and ``dtype``, from the pool when it can.

    Parameters
    ----------
    shape : tuple of int
    dtype : numpy dtype, optional

    Returns
    -------
    ndarray
        C-contiguous, its first byte at a multiple of :data:`ALIGN`; its
        contents are undefined.  Give it back with :func:`give` when done
        (or drop it: it is then freed as usual).
    """
    dtype = np.dtype(dtype)
    n = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
    if n > POOL_BYTES // 4:                     # never pooled
        return _aligned(np.empty(n + ALIGN, dtype=np.uint8), n, shape, dtype)
    raw = None
    with _LOCK:
        fit = [i for i, a in enumerate(_FREE) if a.nbytes >= n + ALIGN]
        if fit:
            raw = _FREE.pop(min(fit, key=lambda i: _FREE[i].nbytes))
    if raw is None:
        raw = np.empty(max(n, dtype.itemsize) + ALIGN, dtype=np.uint8)
    with _LOCK:
        _OUT[id(raw)] = raw
    return _aligned(raw, n, shape, dtype)


def _aligned(raw: np.ndarray, n: int, shape, dtype: np.dtype) -> np.ndarray:
    """The ``n`` bytes of ``raw`` from its first multiple of :data:`ALIGN`, as ``shape``."""
    start = -raw.ctypes.data % ALIGN
    return raw[start:start + n].view(dtype).reshape(shape)


def give(a: np.ndarray) -> None:
    """Return an array from :func:`take` to the pool (any other array is ignored).

    The caller must not use ``a`` (or a view of it) afterwards.
    """
    raw = a.base if isinstance(a, np.ndarray) else None
    with _LOCK:
        if raw is None or _OUT.get(id(raw)) is not raw:
            return                    # not from take(), or given back already
        del _OUT[id(raw)]
        if sum(r.nbytes for r in _FREE) + raw.nbytes <= POOL_BYTES:
            _FREE.append(raw)


def clear() -> None:
    """Free every pooled buffer."""
    with _LOCK:
        _FREE.clear()
