"""numba kernels of :mod:`pipefsi.solve.kernel` (imported on first use: numba
costs about 0.3 s to import, which the command line's start-up does not pay).

Blocks are stored row-major at an offset of a 1-D complex array: ``b x m``
block at ``o`` has entry ``(r, c)`` at ``o + r * m + c``.
"""

from __future__ import annotations

import threading

import numba as nb
import numpy as np

from ._simd import (WIDTH, cload, cstore, vabs, vhmax, vlane, vload, vmax, vprefetch, vstore,
                    vzero)

#: no reassociation: with it LLVM may split sums differently from one
#: compilation to the next (a freshly compiled kernel and the same kernel
#: loaded from numba's cache differed by 4e-15), and results must not
#: depend on the cache
_jit = nb.njit(cache=True, error_model="numpy", nogil=True,
               fastmath={"contract", "nsz", "arcp"})
#: SHA-256 of ``_simd.py``: numba keys this module's cache on this file
#: only, so a change to the vector intrinsics must change this file too
#: (tests/test_kernel.py checks the hash)
SIMD_SOURCE_SHA256 = "887e4d0d2c4ace9b9f119855e454a77d49358554d24519abae21dd1ba5af763b"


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


# ---------------------------------------------------------------------------
# Symmetric path: sparse LDL^T with diagonal pivots, one frequency at a time.
#
# ``K`` of a reciprocal model is complex symmetric.  Its unknowns are taken
# in the block elimination order (inside a block, unknowns with a
# structurally zero diagonal last, so that they have filled in), and the
# factor's pattern is fixed by the symbolic phase (:func:`ldl_symbolic`):
# no block is treated as dense, so the structural zeros inside the blocks
# cost nothing.  The factorisation is left-looking (column ``b`` gathers
# the updates of the columns ``j`` with ``L[b, j] != 0`` in a dense work
# vector), the residual is checked as in the block path, after one step of
# iterative refinement where it is above ``refine_tol``.


@_jit
def ldl_symbolic(n, Ap, Ai):
    """Pattern of the unit lower ``L`` of ``A = L D L^T``.

    Parameters
    ----------
    n : int
    Ap, Ai : int arrays
        CSR of the full symmetric pattern of ``A`` (diagonal optional), rows
        in elimination order, columns sorted.

    Returns
    -------
    Lp, Li : column pointers and (sorted) row indices of ``L`` below the diagonal.
    Rp, Rj, Rk : for each row ``b``, the columns ``j < b`` with ``L[b, j] != 0``
        (``Rj[Rp[b]:Rp[b+1]]``, ascending) and the position of ``L[b, j]`` in
        ``Li`` (``Rk``).
    """
    parent = np.full(n, -1, dtype=np.int64)
    mark = np.full(n, -1, dtype=np.int64)
    # row structures by the row-subtree walk (Davis, Direct Methods, sec. 4.2)
    rcount = np.zeros(n, dtype=np.int64)
    buf = np.empty(n, dtype=np.int64)
    rows_ptr = np.zeros(n + 1, dtype=np.int64)
    cap = 4 * Ai.size + n
    rows_col = np.empty(cap, dtype=np.int64)
    used = 0
    for i in range(n):
        mark[i] = i
        m = 0
        for q in range(Ap[i], Ap[i + 1]):
            k = Ai[q]
            if k >= i:
                continue
            while mark[k] != i:
                buf[m] = k
                m += 1
                mark[k] = i
                if parent[k] == -1:
                    parent[k] = i
                k = parent[k]
                if k == -1 or k >= i:
                    break
        if used + m > cap:
            cap = 2 * (used + m)
            grown = np.empty(cap, dtype=np.int64)
            grown[:used] = rows_col[:used]
            rows_col = grown
        srt = np.sort(buf[:m])
        rows_col[used:used + m] = srt
        used += m
        rows_ptr[i + 1] = used
        rcount[i] = m
    # columns from rows
    ccount = np.zeros(n, dtype=np.int64)
    for t in range(used):
        ccount[rows_col[t]] += 1
    Lp = np.zeros(n + 1, dtype=np.int64)
    for j in range(n):
        Lp[j + 1] = Lp[j] + ccount[j]
    Li = np.empty(used, dtype=np.int64)
    nxt = Lp[:-1].copy()
    Rk = np.empty(used, dtype=np.int64)
    for i in range(n):                      # rows ascending: each column's rows sorted
        for t in range(rows_ptr[i], rows_ptr[i + 1]):
            j = rows_col[t]
            Li[nxt[j]] = i
            Rk[t] = nxt[j]
            nxt[j] += 1
    return Lp, Li, rows_ptr, rows_col[:used].copy(), Rk


@_jit
def ldl_panels(Lp, Li, Rp, Rj, Rk):
    """Panels of the rows of ``L``: runs of consecutive columns ``j, j + 1,
    ...`` in row ``b`` whose rows from ``b`` down are the same (the columns
    of a supernode, or its tail), so that the factor updates row ``b`` by a
    panel with one pass over those rows.

    Returns
    -------
    Pp : (n + 1,) int
        The panels of row ``b`` are ``Pp[b]:Pp[b+1]``.
    Pt : (n_panels + 1,) int
        Panel ``P`` is the entries ``Pt[P]:Pt[P+1]`` of ``Rj, Rk`` (the
        panels of each row are consecutive: ``Pt[Pp[b]] == Rp[b]``).
    """
    n = Rp.size - 1
    Pp = np.zeros(n + 1, dtype=np.int64)
    Pt = np.empty(Rj.size + 1, dtype=np.int64)
    m = 0
    for b in range(n):
        for t in range(Rp[b], Rp[b + 1]):
            new = t == Rp[b]
            if not new:
                j0 = Rj[t - 1]
                j1 = Rj[t]
                tail = Lp[j0 + 1] - Rk[t - 1]
                new = j1 != j0 + 1 or Lp[j1 + 1] - Rk[t] != tail
                if not new:
                    for kk in range(tail):
                        if Li[Rk[t - 1] + kk] != Li[Rk[t] + kk]:
                            new = True
                            break
            if new:
                Pt[m] = t
                m += 1
        Pp[b + 1] = m
    Pt[m] = Rj.size
    return Pp, Pt[:m + 1].copy()


#: entries of L before a column's first that the back substitution
#: prefetches (a few columns ahead of the one it reads)
_PREFETCH_AHEAD = 32

#: frequencies factorised side by side by the LDL^T path, as one SIMD value
#: of each real and imaginary part (:mod:`pipefsi.solve._simd`): every index
#: of the pattern is read once for all of them
LANES = WIDTH


@_jit
def _ldl_factor(Kc, Vc, Ap, Ai, qptr, src, w, Lp, Li, Lc, Dc, Ddc, Rj, Rk, Pp, Pt, xc, Xc, k,
                pivot_tol, rowsum, ld, tiny, want_ld):
    """Assembly, numeric ``K = L D L^T`` and forward substitution of every lane,
    row by row in one pass.

    Every complex array is one ``(2 * entries, LANES)`` float array: the
    real and imaginary parts of entry ``i`` are rows ``2 i`` and ``2 i + 1``
    (adjacent in memory, and half the base pointers of two arrays live in
    the loops: 12-18 % faster than separate real and imaginary arrays,
    measured on the benchmark's networks).  For each row ``b``:

    1. row ``b`` of the upper triangle of ``K`` (``Kc``, CSR ``Ap, Ai``)
       is assembled, entry ``q`` from its terms ``qptr[q]:qptr[q+1]`` of the
       map (source values ``Vc``), summed in registers;
    2. it is scattered into the work vector ``x`` (it is column ``b`` below
       the diagonal), and its entries' ``|re| + |im|`` are added to the row
       sums of ``b`` (in a register) and of the rows ``j > b`` (symmetry);
    3. left-looking updates of ``x`` by the columns ``j`` with
       ``L[b, j] != 0``, panel by panel (``Pp, Pt``: consecutive columns
       with the same rows from ``b`` down, from :func:`ldl_panels`), and
       the forward substitution of row ``b`` of the right-hand sides ``X``
       (unit ``L``);
    4. the pivot ``d_b = x[b]``: ``Dd[b] = d``, ``D[b] = 1 / d`` (``inf`` for
       an exact zero), ``tiny[l]`` where ``|d| <= pivot_tol`` times the
       row sum of ``|re| + |im|`` of ``K`` (at least its largest modulus:
       a nearly singular leading block; the caller solves that frequency
       with pivoting), ``log d`` into ``ld`` if ``want_ld``;
    5. ``L[:, b] = x / d_b`` below the diagonal, clearing ``x``.

    One function on purpose: numba's call of a compiled function with array
    arguments increments and decrements each array's reference count
    (atomically), which per row cost more than the row's arithmetic.

    Returns ``|K|`` of each lane: the largest row sum of ``(|re| + |im|) /
    sqrt(2)``, a lower bound of the infinity norm within a factor
    ``sqrt(2)`` (a residual relative to it is never smaller than relative to
    the norm itself).
    """
    n = Dc.shape[0] // 2
    store_k = Kc.shape[0] > 0
    tol2 = pivot_tol * pivot_tol
    tiny[:] = False
    rowsum[:, :] = 0.0
    knorm = vzero()
    z = vzero()
    for b in range(n):
        # 1-2. row b: each entry summed in registers from its terms, stored,
        # scattered into the work vector and added to the row statistics
        rs = vload(rowsum, b)                         # row b's entries left of b
        for q in range(Ap[b], Ap[b + 1]):
            vr = z
            vi = z
            for t in range(qptr[q], qptr[q + 1]):
                s_ = src[t]
                wt = w[t]
                sr, si = cload(Vc, s_)
                vr = vr + wt * sr
                vi = vi + wt * si
            if store_k:
                cstore(Kc, q, vr, vi)
            j = Ai[q]
            m = vabs(vr) + vabs(vi)
            rs = rs + m
            if j != b:
                vstore(rowsum, j, vload(rowsum, j) + m)
            cstore(xc, j, vr, vi)
        knorm = vmax(knorm, rs)
        # 3. updates by the columns j with L[b, j] != 0, a panel of columns
        # with the same rows below b at a time (their L[b, j] d_j held in
        # registers, four, three, two or one at a time), in ascending j for every
        # row as the column-by-column loop; forward substitution (one
        # right-hand side: y_b summed in registers, not through memory)
        yb_r, yb_i = cload(Xc, b) if k == 1 else (z, z)
        for P in range(Pp[b], Pp[b + 1]):
            t1 = Pt[P]
            k1 = Rk[t1]
            ln = Lp[Rj[t1] + 1] - k1                 # rows b, ... of the panel's columns
            t = t1
            while t < Pt[P + 1]:
                g = min(4, Pt[P + 1] - t)
                # L[b, j] d_j of the g columns, and y_b -= L[b, j] y_j
                o0 = Rk[t]
                o1 = Rk[t + 1] if g > 1 else o0
                o2 = Rk[t + 2] if g > 2 else o0
                o3 = Rk[t + 3] if g > 3 else o0
                t0r, t0i, t1r, t1i, t2r, t2i, t3r, t3i = z, z, z, z, z, z, z, z
                for m in range(g):
                    j = Rj[t + m]
                    lr, lm = cload(Lc, Rk[t + m])
                    dr, di = cload(Ddc, j)
                    tr = lr * dr - lm * di               # L[b, j] d_j
                    ti = lr * di + lm * dr
                    if m == 0:
                        t0r, t0i = tr, ti
                    elif m == 1:
                        t1r, t1i = tr, ti
                    elif m == 2:
                        t2r, t2i = tr, ti
                    else:
                        t3r, t3i = tr, ti
                    if k == 1:                       # y_b -= L[b, j] y_j
                        yr, yi = cload(Xc, j)
                        yb_r = yb_r - (lr * yr - lm * yi)
                        yb_i = yb_i - (lr * yi + lm * yr)
                    else:
                        for c in range(k):
                            bc = b * k + c
                            jc = j * k + c
                            yr, yi = cload(Xc, jc)
                            cr, ci = cload(Xc, bc)
                            cstore(Xc, bc, cr - (lr * yr - lm * yi), ci - (lr * yi + lm * yr))
                if g == 4:
                    for kk in range(ln):
                        r = Li[k1 + kk]
                        cr, ci = cload(xc, r)
                        ar, am = cload(Lc, o0 + kk)
                        cr, ci = (cr - ar * t0r) + am * t0i, (ci - ar * t0i) - am * t0r
                        ar, am = cload(Lc, o1 + kk)
                        cr, ci = (cr - ar * t1r) + am * t1i, (ci - ar * t1i) - am * t1r
                        ar, am = cload(Lc, o2 + kk)
                        cr, ci = (cr - ar * t2r) + am * t2i, (ci - ar * t2i) - am * t2r
                        ar, am = cload(Lc, o3 + kk)
                        cstore(xc, r, (cr - ar * t3r) + am * t3i, (ci - ar * t3i) - am * t3r)
                elif g == 3:
                    for kk in range(ln):
                        r = Li[k1 + kk]
                        cr, ci = cload(xc, r)
                        ar, am = cload(Lc, o0 + kk)
                        cr, ci = (cr - ar * t0r) + am * t0i, (ci - ar * t0i) - am * t0r
                        ar, am = cload(Lc, o1 + kk)
                        cr, ci = (cr - ar * t1r) + am * t1i, (ci - ar * t1i) - am * t1r
                        ar, am = cload(Lc, o2 + kk)
                        cstore(xc, r, (cr - ar * t2r) + am * t2i, (ci - ar * t2i) - am * t2r)
                elif g == 2:
                    for kk in range(ln):
                        r = Li[k1 + kk]
                        cr, ci = cload(xc, r)
                        ar, am = cload(Lc, o0 + kk)
                        cr, ci = (cr - ar * t0r) + am * t0i, (ci - ar * t0i) - am * t0r
                        ar, am = cload(Lc, o1 + kk)
                        cstore(xc, r, (cr - ar * t1r) + am * t1i, (ci - ar * t1i) - am * t1r)
                else:
                    for kk in range(ln):
                        r = Li[k1 + kk]
                        cr, ci = cload(xc, r)
                        ar, am = cload(Lc, o0 + kk)
                        cstore(xc, r, (cr - ar * t0r) + am * t0i, (ci - ar * t0i) - am * t0r)
                t += g
        if k == 1:
            cstore(Xc, b, yb_r, yb_i)
        # 4. the pivot
        dr, di = cload(xc, b)
        cstore(xc, b, z, z)
        cstore(Ddc, b, dr, di)
        a2 = dr * dr + di * di
        inv = 1.0 / a2
        er = dr * inv
        ei = -(di * inv)
        cstore(Dc, b, er, ei)
        small = tol2 * (rs * rs) - a2                 # >= 0: a tiny pivot
        # >= 0 in a lane with a tiny pivot or 1 / |d|^2 out of range
        rare = vmax(small, vmax(a2 - 1e290, 1e-290 - a2))
        if vhmax(rare) >= 0.0 or want_ld:
            for l in range(LANES):                    # the rare lanes, one by one
                if vlane(small, l) >= 0.0:
                    tiny[l] = True
                a = vlane(a2, l)
                d = complex(vlane(dr, l), vlane(di, l))
                if not (1e-290 < a < 1e290):          # 1 / |d|^2 under- or overflows: divide
                    e = complex(np.inf, 0.0) if d == 0 else 1.0 / d
                    Dc[2 * b, l] = e.real
                    Dc[2 * b + 1, l] = e.imag
                if want_ld:
                    ld[l] += -np.inf if d == 0 else np.log(d)
        # 5. column b of L
        er, ei = cload(Dc, b)
        for kk in range(Lp[b], Lp[b + 1]):
            r = Li[kk]
            ar, ai = cload(xc, r)
            cstore(Lc, kk, ar * er - ai * ei, ar * ei + ai * er)
            cstore(xc, r, z, z)
    return knorm * (1.0 / np.sqrt(2.0))


@_jit
def _ldl_back(Lp, Li, Lc, Dc, yc, k):
    """``y <- L^-T D^-1 y``: the rest of the solve after the forward
    substitution, in one pass from the last column (``y_j D_j^-1`` taken at
    column ``j``: the same operations as scaling first).  The factor's
    entries a few columns ahead are prefetched (a large factor is read from
    memory here)."""
    n = Dc.shape[0] // 2
    for j in range(n - 1, -1, -1):
        q0 = Lp[j] - _PREFETCH_AHEAD
        for q in range(max(q0, 0), max(q0 + Lp[j + 1] - Lp[j], 0)):
            vprefetch(Lc, 2 * q)
            vprefetch(Lc, 2 * q + 1)
        er, ei = cload(Dc, j)
        for c in range(k):
            jc = j * k + c
            ar, ai = cload(yc, jc)
            sr, si = ar * er - ai * ei, ar * ei + ai * er
            for q in range(Lp[j], Lp[j + 1]):
                rc = Li[q] * k + c
                lr, lm = cload(Lc, q)
                vr, vi = cload(yc, rc)
                sr = sr - (lr * vr - lm * vi)
                si = si - (lr * vi + lm * vr)
            cstore(yc, jc, sr, si)


@_jit
def _ldl_solve(Lp, Li, Lc, Dc, yc, k):
    """``y <- K^-1 y`` for ``k`` right-hand sides per lane (``y`` (n * k, LANES))."""
    n = Dc.shape[0] // 2
    for j in range(n):
        for c in range(k):
            jc = j * k + c
            sr, si = cload(yc, jc)
            for q in range(Lp[j], Lp[j + 1]):
                rc = Li[q] * k + c
                lr, lm = cload(Lc, q)
                cr, ci = cload(yc, rc)
                cstore(yc, rc, cr - (lr * sr - lm * si), ci - (lr * si + lm * sr))
    _ldl_back(Lp, Li, Lc, Dc, yc, k)


@_jit
def _csr_residual(Kc, Ap, Ai, qptr, src, w, Vc, xc, bv, rv, k, knorm, out):
    """``r = b - K x`` (``K`` symmetric, its upper triangle in ``Kc``, or,
    where ``Kc`` has no rows, summed again from its terms as in
    :func:`_ldl_factor`: the same operations, the same values) and
    ``|r|_inf / (|K| |x|_inf + |b|_inf)`` of every lane into ``out`` (``inf``
    where ``x`` is not finite; ``|K|`` from :func:`_ldl_factor`)."""
    n = Ap.size - 1
    stored = Kc.shape[0] > 0
    z = vzero()
    rv[:, :] = bv
    ri_r, ri_i, xi_r, xi_i = z, z, z, z
    for i in range(n):
        if k == 1:                   # r_i in registers over its row; r_j, j > i, in memory
            ri_r, ri_i = cload(rv, i)
            xi_r, xi_i = cload(xc, i)
        for q in range(Ap[i], Ap[i + 1]):
            j = Ai[q]
            if stored:
                kr, km = cload(Kc, q)
            else:
                kr = z
                km = z
                for t in range(qptr[q], qptr[q + 1]):
                    wt = w[t]
                    sr, si = cload(Vc, src[t])
                    kr = kr + wt * sr
                    km = km + wt * si
            if k == 1:
                ur, ui = cload(xc, j)
                ri_r = (ri_r - kr * ur) + km * ui
                ri_i = (ri_i - kr * ui) - km * ur
                if j != i:
                    cr, ci = cload(rv, j)
                    cstore(rv, j, (cr - kr * xi_r) + km * xi_i, (ci - kr * xi_i) - km * xi_r)
                continue
            for c in range(k):
                ic = i * k + c
                jc = j * k + c
                ur, ui = cload(xc, jc)
                cr, ci = cload(rv, ic)
                cstore(rv, ic, cr - (kr * ur - km * ui), ci - (kr * ui + km * ur))
                if j != i:
                    ur, ui = cload(xc, ic)
                    cr, ci = cload(rv, jc)
                    cstore(rv, jc, cr - (kr * ur - km * ui), ci - (kr * ui + km * ur))
        if k == 1:
            cstore(rv, i, ri_r, ri_i)
    num = vzero()
    xmax = vzero()
    bmax = vzero()
    xsum = vzero()                     # NaN propagates through the sum (not through max)
    for t in range(n * k):
        a, c = cload(rv, t)
        num = vmax(num, a * a + c * c)
        a, c = cload(xc, t)
        x2 = a * a + c * c
        xsum = xsum + x2
        xmax = vmax(xmax, x2)
        a, c = cload(bv, t)
        bmax = vmax(bmax, a * a + c * c)
    for l in range(LANES):
        den = vlane(knorm, l) * np.sqrt(vlane(xmax, l)) + np.sqrt(vlane(bmax, l))
        res = np.sqrt(vlane(num, l)) / den if den > 0 else 0.0
        out[l] = res if (np.isfinite(vlane(xsum, l)) and np.isfinite(res)) else np.inf


@_jit
def _ldl_lanes_in(values, b, perm, f0, Vc, Bc):
    """Source values and right-hand sides (``b[f, perm[t], c]`` into row
    ``t * k + c``) of frequencies ``f0 ...`` into the lanes (lanes past the
    end repeat the last frequency).  Entry by entry, the lanes innermost:
    the lanes' rows are read side by side and the lane arrays written in
    order (lane by lane wrote each lane array eight times over with a
    stride, from memory once a large network's arrays leave the cache)."""
    nf = values.shape[0]
    k = b.shape[2]
    fl = np.empty(LANES, dtype=np.int64)
    for l in range(LANES):
        fl[l] = min(f0 + l, nf - 1)
    for s_ in range(values.shape[1]):
        for l in range(LANES):
            v = values[fl[l], s_]
            Vc[2 * s_, l] = v.real
            Vc[2 * s_ + 1, l] = v.imag
    for t in range(perm.size):
        for c in range(k):
            for l in range(LANES):
                v = b[fl[l], perm[t], c]
                Bc[2 * (t * k + c), l] = v.real
                Bc[2 * (t * k + c) + 1, l] = v.imag


@_jit
def _ldl_lanes_out(Xc, perm, f0, x):
    """The lanes' solutions into ``x[f0 + l, perm[t], c]`` (entry by entry,
    the lanes innermost, as :func:`_ldl_lanes_in`)."""
    k = x.shape[2]
    nl = min(LANES, x.shape[0] - f0)
    for t in range(perm.size):
        for c in range(k):
            for l in range(nl):
                x[f0 + l, perm[t], c] = complex(Xc[2 * (t * k + c), l],
                                                Xc[2 * (t * k + c) + 1, l])


@_jit
def solve_all_ldl(values, b, x, perm, res, ld_out, want_ld, refine_tol, pivot_tol, Ap, Ai,
                  qptr, Lp, Li, Rj, Rk, Pp, Pt, src, w, Kc, Lc, Dc, Ddc, xc, Vc, Bc, Xc, Rc,
                  rowsum):
    """Assemble, factorise (sparse LDL^T), solve and check at every frequency,
    :data:`LANES` frequencies at a time.

    ``b`` (n, size, k) holds the right-hand sides and ``x`` (n, size, k)
    receives the solutions, both in the unknowns' order (``perm[t]`` is the
    unknown at position ``t`` of the elimination order); ``res`` (n,) the relative residuals,
    ``ld_out`` (n,) ``log det K`` when ``want_ld``.  Entry ``q`` of the CSR
    upper triangle of ``K`` (``Ap, Ai``) is the sum of the terms
    ``qptr[q]:qptr[q+1]``, ``w[t] * values[:, src[t]]`` (real weights).  A frequency with a pivot
    below ``pivot_tol`` (see :func:`_ldl_factor`) gets ``res = inf``.

    ``Kc ... rowsum`` are the work arrays (``(2 * entries, LANES)`` floats,
    ``rowsum`` ``(size, LANES)``; see
    :class:`pipefsi.solve.kernel.LDLWorkspace`), reused from chunk to chunk
    (allocating a large network's factor for every chunk cost as much as a
    fifth of the solve).  ``Kc`` with no rows: the assembled ``K`` is not
    kept for the residual but summed again from its terms (a large network,
    whose factor no longer stays in cache: that reads far fewer bytes).
    """
    nf = values.shape[0]
    n = Ap.size - 1
    k = b.shape[2]
    nk = n * k
    xc[:, :] = 0.0                    # the factor's work vector starts (and ends) at zero
    ld = np.zeros(LANES, dtype=np.complex128)
    tiny = np.zeros(LANES, dtype=np.bool_)
    again = np.zeros(LANES, dtype=np.bool_)
    out = np.zeros(LANES)
    for f0 in range(0, nf, LANES):
        _ldl_lanes_in(values, b, perm, f0, Vc, Bc)
        ld[:] = 0
        Xc[:, :] = Bc
        knorm = _ldl_factor(Kc, Vc, Ap, Ai, qptr, src, w, Lp, Li, Lc, Dc, Ddc, Rj, Rk, Pp, Pt,
                            xc, Xc, k, pivot_tol, rowsum, ld, tiny, want_ld)
        if nk > 0:
            _ldl_back(Lp, Li, Lc, Dc, Xc, k)
            _csr_residual(Kc, Ap, Ai, qptr, src, w, Vc, Xc, Bc, Rc, k, knorm, out)
            refine = False
            for l in range(LANES):
                again[l] = np.isfinite(out[l]) and out[l] > refine_tol
                refine = refine or again[l]
            if refine:          # one step of iterative refinement, in the lanes that need it
                _ldl_solve(Lp, Li, Lc, Dc, Rc, k)
                for t in range(nk):
                    for l in range(LANES):
                        if again[l]:
                            Xc[2 * t, l] += Rc[2 * t, l]
                            Xc[2 * t + 1, l] += Rc[2 * t + 1, l]
                _csr_residual(Kc, Ap, Ai, qptr, src, w, Vc, Xc, Bc, Rc, k, knorm, out)
        else:
            out[:] = 0.0
        _ldl_lanes_out(Xc, perm, f0, x)
        for l in range(min(LANES, nf - f0)):
            f = f0 + l
            res[f] = np.inf if tiny[l] else out[l]
            if want_ld:
                ld_out[f] = ld[l]


#: the functions of the LDL^T path that take the lanes from :mod:`._simd`
_LANE_FUNCTIONS = ("_ldl_factor", "_ldl_back", "_ldl_solve", "_csr_residual", "_ldl_lanes_in",
                   "_ldl_lanes_out", "solve_all_ldl")
_WIDE: dict = {}
_WIDE_LOCK = threading.Lock()


def lane_kernels(width: int):
    """The LDL^T path's compiled functions for ``width`` lanes, as a dict
    name -> dispatcher (``solve_all_ldl`` the entry point).

    For :data:`LANES` the functions of this module; otherwise the same
    Python functions compiled once more against
    :func:`pipefsi.solve._simd.instance` of ``width`` lanes (their globals
    swapped, each clone calling the other clones), each under its own name
    (``<name>_w<width>``), so that numba caches them beside the originals.
    The operations of each lane are the same: a frequency's solution does
    not depend on the number of lanes (tested)."""
    width = int(width)
    if width == LANES:
        return {name: globals()[name] for name in _LANE_FUNCTIONS}
    with _WIDE_LOCK:                              # one set of clones per width, whatever the threads
        return _WIDE[width] if width in _WIDE else _clone_lane_kernels(width)


def _clone_lane_kernels(width: int) -> dict:
    """The clones of :func:`lane_kernels` for ``width`` lanes (called once per width)."""
    import types

    from . import _simd
    simd = _simd.instance(width)
    g = dict(globals())
    g.update({name: getattr(simd, name) for name in simd.__all__})
    g["LANES"] = width
    suffix = f"_w{width}"
    clones = {}
    for name in _LANE_FUNCTIONS:
        f = globals()[name].py_func
        c = types.FunctionType(f.__code__, g, f.__name__ + suffix, f.__defaults__,
                               f.__closure__)
        c.__qualname__ = f.__qualname__ + suffix
        c.__module__ = f.__module__
        c.__doc__ = f.__doc__
        clones[name] = _jit(c)
    g.update(clones)                             # the clones call each other
    _WIDE[width] = clones
    return clones
