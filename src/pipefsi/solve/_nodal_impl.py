"""numba helpers of :mod:`pipefsi.solve.nodal` (imported on first use).

The assembly map's construction, which the NumPy version did in some
forty array operations of a few microseconds each (a third of the set-up of
a small model): the same entries, in the same order, with the same
floating-point operations, so that the map is identical bit for bit (the
duplicates are still summed by NumPy's ``add.reduceat``, whose pairwise
order is NumPy's own).
"""

from __future__ import annotations

import numba as nb
import numpy as np

_jit = nb.njit(cache=True, error_model="numpy", nogil=True)


@_jit
def segment_terms(aa, bb, ii, jj, tt, Q, dofs, seg, seg_offset, block_of, pos_in_block,
                  bsize, pair_keys, pair_offs, n_blocks, scale, force_scale):
    """The assembly terms of one group's segments.

    Candidate ``c`` of segment ``s`` (``seg[s]`` its index) is the global
    pair ``(dofs[s, aa[c]], dofs[s, bb[c]])`` of the local nonzero ``tt[c]``
    at ``(ii[c], jj[c])``, with the weight ``Q[s, aa[c], ii[c]] Q[s, bb[c],
    jj[c]]``; a term is kept where both unknowns exist and the weight is
    nonzero, segment by segment and candidate by candidate.

    Returns ``(tgt, src, val, ok)``: flat targets (the block pair's offset,
    from the sorted ``pair_keys = i * n_blocks + j``, plus the position in
    the block), sources ``seg_offset[seg[s]] + tt[c]``, scaled weights
    ``w scale[a] scale[b] / force_scale``, and False if a pair was missing
    from the pattern.
    """
    m, q = dofs.shape[0], aa.shape[0]
    tgt = np.empty(m * q, dtype=np.int64)
    src = np.empty(m * q, dtype=np.int64)
    val = np.empty(m * q)
    n = 0
    ok = True
    for s in range(m):
        for c in range(q):
            ga = dofs[s, aa[c]]
            gb = dofs[s, bb[c]]
            w = Q[s, aa[c], ii[c]] * Q[s, bb[c], jj[c]]
            if ga < 0 or gb < 0 or w == 0:
                continue
            br = block_of[ga]
            bc = block_of[gb]
            key = br * n_blocks + bc
            p = min(np.searchsorted(pair_keys, key), pair_keys.size - 1)
            if pair_keys.size == 0 or pair_keys[p] != key:
                ok = False
                continue
            tgt[n] = pair_offs[p] + pos_in_block[ga] * bsize[bc] + pos_in_block[gb]
            src[n] = seg_offset[seg[s]] + tt[c]
            val[n] = w * scale[ga] * scale[gb] / force_scale
            n += 1
    return tgt[:n], src[:n], val[:n], ok


@_jit
def canonical(tgt, src, n_src):
    """The order of the terms sorted by target, then source (two stable
    counting sorts, by source and then by target), and the start of each run
    of equal ``(tgt, src)`` in it: ``np.add.reduceat(val[order], first)``
    sums the duplicates in their order (the canonical form of scipy's CSR
    conversion).  Returns ``(order, first)``."""
    n = tgt.size
    by_src = _counting_order(src, np.arange(n), n_src)
    n_tgt = tgt.max() + 1 if n else 0
    order = _counting_order(tgt, by_src, n_tgt)
    first = np.empty(n, dtype=np.int64)
    k = 0
    for t in range(n):
        if t == 0 or tgt[order[t]] != tgt[order[t - 1]] or src[order[t]] != src[order[t - 1]]:
            first[k] = t
            k += 1
    return order, first[:k]


@_jit
def _counting_order(key, order, n_keys):
    """``order`` stably re-sorted by ``key[order]`` (keys in ``[0, n_keys)``)."""
    count = np.zeros(n_keys + 1, dtype=np.int64)
    for o in order:
        count[key[o] + 1] += 1
    for i in range(n_keys):
        count[i + 1] += count[i]
    out = np.empty(order.size, dtype=np.int64)
    for o in order:
        out[count[key[o]]] = o
        count[key[o]] += 1
    return out
