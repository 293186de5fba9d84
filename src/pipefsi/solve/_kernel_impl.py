"""numba kernels of :mod:`pipefsi.solve.kernel` (imported on first use: numba
costs about 0.3 s to import, which the command line's start-up does not pay).

Blocks are stored row-major at an offset of a 1-D complex array: ``b x m``
block at ``o`` has entry ``(r, c)`` at ``o + r * m + c``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

_jit = nb.njit(cache=True, error_model="numpy", nogil=True,
               fastmath={"contract", "reassoc", "nsz", "arcp"})


@_jit
def _recip(d):
    """``1 / d``, and ``inf`` for an exactly zero pivot (numba raises instead)."""
    if d == 0:
        return complex(np.inf, 0.0)
    return 1.0 / d


@_jit
def _lu(W, o, b, piv, po):
    """In-place LU with partial pivoting of the ``b x b`` block at ``W[o]``;
    row swaps into ``piv[po:po+b]``.  Returns ``log det`` of the block (a
    zero pivot gives a real part of ``-inf``)."""
    ld = 0j
    for k in range(b):
        m = k
        amax = abs(W[o + k * b + k])
        for r in range(k + 1, b):
            a = abs(W[o + r * b + k])
            if a > amax:
                amax = a
                m = r
        piv[po + k] = m
        if m != k:
            for c in range(b):
                t = W[o + k * b + c]
                W[o + k * b + c] = W[o + m * b + c]
                W[o + m * b + c] = t
            ld += 1j * np.pi
        d = W[o + k * b + k]
        if d == 0:
            ld += -np.inf
            continue
        ld += np.log(d)
        inv_d = 1.0 / d
        for r in range(k + 1, b):
            lr = W[o + r * b + k]
            if lr != 0:
                lr = lr * inv_d
                W[o + r * b + k] = lr
                for c in range(k + 1, b):
                    W[o + r * b + c] -= lr * W[o + k * b + c]
    return ld


@_jit
def _lu_solve(W, o, b, piv, po, X, xo, m):
    """``X <- A^{-1} X`` for the LU of ``_lu`` at ``W[o]`` and the ``b x m``
    block at ``X[xo]``."""
    for k in range(b):
        r = piv[po + k]
        if r != k:
            for c in range(m):
                t = X[xo + k * m + c]
                X[xo + k * m + c] = X[xo + r * m + c]
                X[xo + r * m + c] = t
    for k in range(b):
        for r in range(k + 1, b):
            lr = W[o + r * b + k]
            if lr != 0:
                for c in range(m):
                    X[xo + r * m + c] -= lr * X[xo + k * m + c]
    for k in range(b - 1, -1, -1):
        for c2 in range(k + 1, b):
            u = W[o + k * b + c2]
            if u != 0:
                for c in range(m):
                    X[xo + k * m + c] -= u * X[xo + c2 * m + c]
        inv_d = _recip(W[o + k * b + k])
        for c in range(m):
            X[xo + k * m + c] *= inv_d


@_jit
def _gemm_sub(C, oc, A, oa, B, ob, bi, bp, bj):
    """``C[bi x bj] -= A[bi x bp] @ B[bp x bj]`` (zero entries of ``A`` skipped)."""
    for r in range(bi):
        for k in range(bp):
            a = A[oa + r * bp + k]
            if a != 0:
                for c in range(bj):
                    C[oc + r * bj + c] -= a * B[ob + k * bj + c]


@_jit
def _factorise(W, piv, bsize, ustart, order, off_pp, nbr_ptr, nbr_blk, off_pj, off_jp,
               upd_ptr, upd_off):
    ld = 0j
    for s in range(order.size):
        p = order[s]
        bp = bsize[p]
        o = off_pp[s]
        ld += _lu(W, o, bp, piv, ustart[p])
        q0 = nbr_ptr[s]
        nn = nbr_ptr[s + 1] - q0
        for a in range(nn):
            _lu_solve(W, o, bp, piv, ustart[p], W, off_pj[q0 + a], bsize[nbr_blk[q0 + a]])
        u = upd_ptr[s]
        for a in range(nn):
            i = nbr_blk[q0 + a]
            for c in range(nn):
                j = nbr_blk[q0 + c]
                _gemm_sub(W, upd_off[u + a * nn + c], W, off_jp[q0 + a], W, off_pj[q0 + c],
                          bsize[i], bp, bsize[j])
    return ld


@_jit
def _substitute(W, piv, y, k, bsize, ustart, order, off_pp, nbr_ptr, nbr_blk, off_pj, off_jp):
    for s in range(order.size):
        p = order[s]
        bp = bsize[p]
        _lu_solve(W, off_pp[s], bp, piv, ustart[p], y, ustart[p] * k, k)
        for q in range(nbr_ptr[s], nbr_ptr[s + 1]):
            i = nbr_blk[q]
            _gemm_sub(y, ustart[i] * k, W, off_jp[q], y, ustart[p] * k, bsize[i], bp, k)
    for s in range(order.size - 1, -1, -1):
        p = order[s]
        bp = bsize[p]
        for q in range(nbr_ptr[s], nbr_ptr[s + 1]):
            j = nbr_blk[q]
            _gemm_sub(y, ustart[p] * k, W, off_pj[q], y, ustart[j] * k, bp, bsize[j], k)


@_jit
def _residual(K0, y, b0, r, rowsum, k, bsize, ustart, pair_i, pair_j, pair_off):
    r[:] = -b0
    rowsum[:] = 0.0
    for q in range(pair_i.size):
        i = pair_i[q]
        j = pair_j[q]
        o = pair_off[q]
        bi = bsize[i]
        bj = bsize[j]
        for rr in range(bi):
            ri = ustart[i] + rr
            for cc in range(bj):
                a = K0[o + rr * bj + cc]
                if a != 0:
                    rowsum[ri] += abs(a)
                    cj = ustart[j] + cc
                    for m in range(k):
                        r[ri * k + m] += a * y[cj * k + m]
    num = 0.0
    for v in r:
        num = max(num, abs(v))
    xmax = 0.0
    finite = True
    for v in y:
        a = abs(v)
        if not np.isfinite(a):
            finite = False
        xmax = max(xmax, a)
    bmax = 0.0
    for v in b0:
        bmax = max(bmax, abs(v))
    den = rowsum.max() * xmax + bmax
    res = num / den if den > 0 else 0.0
    if not finite or not np.isfinite(res):
        return np.inf
    return res


@_jit
def solve_all(values, y, res, ld_out, want_ld, F, bsize, ustart, order, off_pp, nbr_ptr,
              nbr_blk, off_pj, off_jp, upd_ptr, upd_off, pair_i, pair_j, pair_off, tgt, src,
              w, k):
    """Assemble, factorise, solve and check at every frequency (row of ``values``).

    ``y`` (n, size * k) holds the block-ordered right-hand sides on entry and
    the solutions on return; ``res`` (n,) the relative residuals, ``ld_out``
    (n,) ``log det K`` when ``want_ld``.
    """
    n = values.shape[0]
    size = bsize.sum()
    W = np.zeros(F, dtype=np.complex128)
    K0 = np.zeros(F, dtype=np.complex128)
    piv = np.zeros(size, dtype=np.int64)
    r = np.empty(size * k, dtype=np.complex128)
    rowsum = np.empty(size)
    b0 = np.empty(size * k, dtype=np.complex128)
    for f in range(n):
        W[:] = 0
        for t in range(tgt.size):
            W[tgt[t]] += w[t] * values[f, src[t]]
        K0[:] = W
        yf = y[f]
        b0[:] = yf
        ld = _factorise(W, piv, bsize, ustart, order, off_pp, nbr_ptr, nbr_blk, off_pj,
                        off_jp, upd_ptr, upd_off)
        if want_ld:
            ld_out[f] = ld
        _substitute(W, piv, yf, k, bsize, ustart, order, off_pp, nbr_ptr, nbr_blk, off_pj,
                    off_jp)
        res[f] = _residual(K0, yf, b0, r, rowsum, k, bsize, ustart, pair_i, pair_j, pair_off)


@_jit
def multiply_all(values, x, out, F, bsize, ustart, pair_i, pair_j, pair_off, tgt, src, w, k):
    """``out[f] = K(values[f]) @ x[f]`` in block order (``x``, ``out``: (n, size * k))."""
    n = values.shape[0]
    W = np.zeros(F, dtype=np.complex128)
    for f in range(n):
        W[:] = 0
        for t in range(tgt.size):
            W[tgt[t]] += w[t] * values[f, src[t]]
        of = out[f]
        xf = x[f]
        of[:] = 0
        for q in range(pair_i.size):
            i = pair_i[q]
            j = pair_j[q]
            _gemm_sub(of, ustart[i] * k, W, pair_off[q], xf, ustart[j] * k, bsize[i], bsize[j], k)
        for t in range(of.size):
            of[t] = -of[t]
