"""Exact dynamic stiffness of a line segment from its closed-form field matrix.

The element interface of the solver core.  Any element whose field equations
``dS/dz = A(omega) S`` have a constant ``A`` along its axis (straight pipes
and hoses; a bend in its rotating frame) gives, per frequency, a 14x14
**end stiffness** ``K`` between its two ends::

    [ -g(0) ]       [ q(0) ]      q = (u, theta, zeta)     (END_DISPLACEMENTS)
    [  g(l) ]  = K  [ q(l) ],     g = (F, M, -P)           (END_FORCES, END_FORCE_SIGN)

``-g(0)`` and ``g(l)`` are the generalised forces that the nodes exert on the
element: force, moment and the end pressure (``+P(0)``, ``-P(l)``).  ``K``
is complex symmetric (reciprocity); undamped, it is real and decreases with
``omega`` between its poles (a Foster function in the canonical pairs),
which is what the Wittrick-Williams count needs.  With the liquid volume as
the displacement, ``K`` stays finite as ``omega -> 0`` (an incompressible
or massless liquid gives no ill-conditioned terms).

Stability at any frequency and length
-------------------------------------
The field matrix of the whole element grows like ``exp(|lambda| l)`` and
loses every digit of ``K`` at high ``|lambda| l``.  Instead the element is
cut into ``2^m`` equal pieces with ``|lambda| h <= 3`` (entries of ``T(h)``
at most ``e^3``; no piece has a clamped-end resonance, which needs
``|lambda| h >= pi``), the stiffness of one piece comes from ``T(h)`` by
:func:`stiffness_from_transfer`, and two equal halves are joined ``m`` times
by condensing their common end (:func:`join`).  Only ``m = log2(pieces)``
small solves per frequency, and no growing exponential is ever formed: the
joined stiffness relates end displacements to end forces, in which decaying
waves stay bounded.

Clamped-end determinant
-----------------------
``K`` has poles at the element's clamped-end resonances (all end unknowns
held), the zeros of ``D(omega) = det T12(l)`` (``T12`` maps ``g(0)`` to
``q(l)`` at ``q(0) = 0``).  ``D`` is entire and, joining halves ``A, B``,
``det T12^AB = det(K22^A + K11^B) det T12^A det T12^B`` (up to sign), so
:func:`log D` is accumulated along the joins without overflow.  The
determinant of the station-level system of the whole model equals
``det K_model * prod_e D_e`` up to a constant, which is how the eigensolver
counts natural frequencies with the small node system.
"""

from __future__ import annotations

import functools

import math
from collections.abc import Callable

import numpy as np

from ..state import END_DISPLACEMENTS, END_FORCE_SIGN, END_FORCES, N_END, N_STATE

__all__ = ["END_ORDER", "to_end_order", "stiffness_from_transfer", "join", "negative_count",
           "segment_stiffness", "block_segment_stiffness", "doublings", "MAX_PIECE_KL"]

#: State indices in end order ``(q, g)``, and their signs.
END_ORDER = np.array(END_DISPLACEMENTS + END_FORCES)
END_SIGN = np.concatenate([np.ones(N_END), END_FORCE_SIGN])

#: Bound on ``|lambda| h`` of the pieces whose field matrix is formed.
MAX_PIECE_KL = 3.0


def to_end_order(T: np.ndarray) -> np.ndarray:
    """A state-space matrix ``(..., 14, 14)`` rewritten on ``(q, g)``."""
    s = END_SIGN
    return T[..., END_ORDER[:, None], END_ORDER[None, :]] * (s[:, None] * s[None, :])


def _logdet(M: np.ndarray) -> np.ndarray:
    sign, logabs = np.linalg.slogdet(M)
    return logabs + 1j * np.angle(sign)


def stiffness_from_transfer(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """End stiffness and ``log det T12`` of a short piece from its field matrix.

    Parameters
    ----------
    T : (..., 14, 14) complex
        Field matrix in end order (:func:`to_end_order`), ``[q; g](h) = T [q; g](0)``.

    Returns
    -------
    K : (..., 14, 14) complex
        ``[[T12^-1 T11, -T12^-1], [-T12^-T, T22 T12^-1]]``; the lower-left
        block is written as the transpose of the upper-right (``T`` is
        symplectic, so they are equal) and the diagonal blocks are
        symmetrised, which keeps ``K`` exactly reciprocal.
    logdet : (...,) complex
        ``log det T12``.
    """
    n = N_END
    T11, T12 = T[..., :n, :n], T[..., :n, n:]
    T22 = T[..., n:, n:]
    iT12 = np.linalg.inv(T12)
    K = np.empty(T.shape, dtype=complex)
    K11 = iT12 @ T11
    K22 = T22 @ iT12
    K[..., :n, :n] = 0.5 * (K11 + np.swapaxes(K11, -1, -2))
    K[..., n:, n:] = 0.5 * (K22 + np.swapaxes(K22, -1, -2))
    K[..., :n, n:] = -iT12
    K[..., n:, :n] = -np.swapaxes(iT12, -1, -2)
    return K, _logdet(T12)


def negative_count(M: np.ndarray) -> np.ndarray:
    """Number of negative eigenvalues of real symmetric ``(..., k, k)`` matrices.

    Scaled by the square roots of the diagonal first (a congruence, so the
    inertia is unchanged -- Sylvester), because the unknowns of different
    kinds differ by many orders of magnitude.
    """
    Mr = 0.5 * (M + np.swapaxes(M, -1, -2)).real
    d = np.abs(np.diagonal(Mr, axis1=-2, axis2=-1))
    d = 1.0 / np.sqrt(np.where(d > 0, d, 1.0))
    ev = np.linalg.eigvalsh(Mr * d[..., :, None] * d[..., None, :])
    return np.count_nonzero(ev < 0, axis=-1)


def join(KA: np.ndarray, KB: np.ndarray, *, count: bool = False):
    """Stiffness of two segments end to end, their common end condensed.

    Parameters
    ----------
    KA, KB : (..., 14, 14) complex
        End stiffnesses of the first and the second segment (same frame).

    count : bool, optional
        Also return the number of negative eigenvalues of the pivot (real
        frequencies of an undamped segment): the clamped-end resonances of
        the joined segment below ``omega`` are those of its parts plus this
        number (Wittrick & Williams 1971, substructures).

    Returns
    -------
    K : (..., 14, 14) complex
    logdet : (...,) complex
        ``log det(KA22 + KB11)``, the pivot of the condensation.
    negative : (...,) int
        With ``count``.
    """
    n = N_END
    a11, a12, a21, a22 = KA[..., :n, :n], KA[..., :n, n:], KA[..., n:, :n], KA[..., n:, n:]
    b11, b12, b21, b22 = KB[..., :n, :n], KB[..., :n, n:], KB[..., n:, :n], KB[..., n:, n:]
    pivot = a22 + b11
    X = np.linalg.solve(pivot, np.concatenate([a21, b12], axis=-1))
    XA, XB = X[..., :n], X[..., n:]
    K = np.empty(KA.shape, dtype=complex)
    K11, K22 = a11 - a12 @ XA, b22 - b21 @ XB
    K[..., :n, :n] = 0.5 * (K11 + np.swapaxes(K11, -1, -2))
    K[..., :n, n:] = -a12 @ XB
    K[..., n:, :n] = np.swapaxes(K[..., :n, n:], -1, -2)
    K[..., n:, n:] = 0.5 * (K22 + np.swapaxes(K22, -1, -2))
    if count:
        return K, _logdet(pivot), negative_count(pivot)
    return K, _logdet(pivot)


def doublings(kmax: float, length: float) -> int:
    """``m`` such that pieces of ``length / 2^m`` have ``kmax h <= MAX_PIECE_KL``."""
    ratio = kmax * length / MAX_PIECE_KL
    return 0 if ratio <= 1.0 else int(math.ceil(math.log2(ratio) - 1e-12))


def segment_stiffness(field_matrices: Callable[[np.ndarray, np.ndarray], np.ndarray],
                      omega: np.ndarray, lengths: np.ndarray, kmax: float, *,
                      count: bool = False):
    """End stiffness and clamped-end log-determinant of segments of given lengths.

    Parameters
    ----------
    field_matrices : callable
        ``field_matrices(omega (n,), h (k,)) -> (n, k, 14, 14)`` local field
        matrices in state order.
    omega : (n,) complex
        Angular frequencies [rad/s].
    lengths : (k,) float
        Segment lengths [m], > 0.
    kmax : float
        Bound on ``|lambda|`` [1/m] over the frequencies (sets the pieces).
    count : bool, optional
        Also count the clamped-end resonances below each (real) ``omega`` of
        an undamped segment: a piece with ``|lambda| h <= 3`` has none, and
        each join adds the negative eigenvalues of its pivot
        (:func:`join`), once per pair of pieces it joins.

    Returns
    -------
    K : (n, k, 14, 14) complex
        Local end stiffness per frequency and length.
    logdet : (n, k) complex
        ``log D = log det T12(l)`` up to a constant (sign).
    clamped : (n, k) int
        With ``count``: the clamped-end count ``J0`` of each segment.
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=complex))
    L = np.atleast_1d(np.asarray(lengths, dtype=float))
    ms = np.array([doublings(kmax, float(x)) for x in L], dtype=int)
    K, ld = stiffness_from_transfer(to_end_order(field_matrices(omega, L / 2.0 ** ms)))
    ld = ld * 2.0 ** ms
    J0 = np.zeros(ld.shape, dtype=np.int64) if count else None
    for j in range(int(ms.max(initial=0))):
        sel = np.flatnonzero(ms > j)
        Kj = K[:, sel] if sel.size < L.shape[0] else K
        res = join(Kj, Kj, count=count)
        K[:, sel] = res[0]
        mult = 2 ** (ms[sel] - 1 - j)
        ld[:, sel] += res[1] * mult
        if count:
            J0[:, sel] += res[2] * mult
    if count:
        return K, ld, J0
    return K, ld


# ------------------------------------------------------------------------
# Decoupled blocks: the same algebra on 2x2 (and 1x1) end blocks, in closed
# form and elementwise over frequencies and lengths (no LAPACK calls).

def _inv2(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse and determinant of ``(..., 2, 2)`` matrices."""
    det = a[..., 0, 0] * a[..., 1, 1] - a[..., 0, 1] * a[..., 1, 0]
    inv = np.empty_like(a)
    with np.errstate(all="ignore"):
        r = 1.0 / det
        inv[..., 0, 0] = a[..., 1, 1] * r
        inv[..., 1, 1] = a[..., 0, 0] * r
        inv[..., 0, 1] = -a[..., 0, 1] * r
        inv[..., 1, 0] = -a[..., 1, 0] * r
    return inv, det


def _mm2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for ``(..., 2, 2)`` matrices, elementwise (numpy's matmul is slow on 2x2)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), dtype=complex)
    a00, a01, a10, a11 = a[..., 0, 0], a[..., 0, 1], a[..., 1, 0], a[..., 1, 1]
    b00, b01, b10, b11 = b[..., 0, 0], b[..., 0, 1], b[..., 1, 0], b[..., 1, 1]
    out[..., 0, 0] = a00 * b00 + a01 * b10
    out[..., 0, 1] = a00 * b01 + a01 * b11
    out[..., 1, 0] = a10 * b00 + a11 * b10
    out[..., 1, 1] = a10 * b01 + a11 * b11
    return out


def _neg2(a: np.ndarray) -> np.ndarray:
    """Negative eigenvalues of real symmetric ``(..., 2, 2)`` matrices (signs of det and trace)."""
    ar = a.real
    det = ar[..., 0, 0] * ar[..., 1, 1] - ar[..., 0, 1] * ar[..., 1, 0]
    tr_neg = (ar[..., 0, 0] < 0) | ((ar[..., 0, 0] == 0) & (ar[..., 1, 1] < 0))
    return np.where(det < 0, 1, np.where(tr_neg, 2, 0))


def _sym(a: np.ndarray) -> np.ndarray:
    return 0.5 * (a + np.swapaxes(a, -1, -2))


def _base2(T: np.ndarray):
    """End stiffness blocks of a piece from a block field matrix ``(..., 2d, 2d)``."""
    d = T.shape[-1] // 2
    T11, T12, T21, T22 = T[..., :d, :d], T[..., :d, d:], T[..., d:, :d], T[..., d:, d:]
    if d == 2:
        iT, det = _inv2(T12)
        K11, K22 = _sym(_mm2(iT, T11)), _sym(_mm2(T22, iT))
    else:
        det = T12[..., 0, 0]
        with np.errstate(all="ignore"):
            iT = 1.0 / T12
        K11, K22 = iT * T11, T22 * iT
    return (K11, -iT, -np.swapaxes(iT, -1, -2), K22), np.log(det.astype(complex))


def _join2(A, B, count: bool):
    """Join two segments' end blocks ``(K11, K12, K21, K22)``; returns blocks, log det pivot, negatives."""
    a11, a12, a21, a22 = A
    b11, b12, b21, b22 = B
    pv = a22 + b11
    if pv.shape[-1] == 2:
        ip, det = _inv2(pv)
        neg = _neg2(pv) if count else None
        mm = _mm2
    else:
        det = pv[..., 0, 0]
        with np.errstate(all="ignore"):
            ip = 1.0 / pv
        neg = (det.real < 0).astype(int) if count else None
        mm = np.multiply
    XA, XB = mm(ip, a21), mm(ip, b12)
    K12 = -mm(a12, XB)
    # symmetric in exact arithmetic: keep it so to the last bit (reciprocity)
    return ((_sym(a11 - mm(a12, XA)), K12, np.swapaxes(K12, -1, -2), _sym(b22 - mm(b21, XB))),
            np.log(det.astype(complex)), neg)


def block_nonzeros(end_blocks: dict) -> tuple[np.ndarray, np.ndarray]:
    """Positions ``(rows, cols)`` in the 14x14 end stiffness that the blocks fill,
    in the order of :func:`block_segment_stiffness` with ``dense=False``
    (read-only arrays, found once per block layout)."""
    return _block_nonzeros(tuple((d, tuple(end_blocks[d])) for d in sorted(end_blocks,
                                                                        reverse=True)))


@functools.lru_cache(maxsize=16)
def _block_nonzeros(layout: tuple) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = [], []
    for _, blocks in layout:
        for e in blocks:
            idx = np.concatenate([np.array(e), np.array(e) + N_END])
            rows.append(np.repeat(idx, idx.size))
            cols.append(np.tile(idx, idx.size))
    out = np.concatenate(rows), np.concatenate(cols)
    for a in out:
        a.setflags(write=False)
    return out


def block_segment_stiffness(field_blocks: Callable[[np.ndarray, np.ndarray], dict],
                            end_blocks: dict, omega: np.ndarray, lengths: np.ndarray,
                            kmax: float, *, count: bool = False, dense: bool = True):
    """:func:`segment_stiffness` for an element whose field equations decouple into blocks.

    Parameters
    ----------
    field_blocks : callable
        ``field_blocks(omega (n,), h (k,)) -> {d: (n, k, b, 2d, 2d)}``: the
        field matrices of the ``b`` blocks with ``d`` end displacements, in
        their ``(q, g)`` order.
    end_blocks : dict
        ``d ->`` per block the positions of its end displacements among the 7.
    omega, lengths, kmax, count
        As :func:`segment_stiffness`.
    dense : bool, optional
        Return ``K`` as ``(n, k, 14, 14)``; otherwise only its nonzeros,
        ``(n, k, nnz)`` at the positions of :func:`block_nonzeros`.

    Returns
    -------
    As :func:`segment_stiffness`.
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=complex))
    L = np.atleast_1d(np.asarray(lengths, dtype=float))
    n, k = omega.shape[0], L.shape[0]
    ms = np.array([doublings(kmax, float(x)) for x in L], dtype=int)
    Tb = field_blocks(omega, L / 2.0 ** ms)
    K = np.zeros((n, k, N_STATE, N_STATE), dtype=complex) if dense else []
    ld = np.zeros((n, k), dtype=complex)
    J0 = np.zeros((n, k), dtype=np.int64) if count else None
    mmax = int(ms.max(initial=0))
    for d in sorted(Tb, reverse=True):
        blk, lb = _base2(Tb[d])                         # (n, k, b, d, d) each
        ldb = lb * (2.0 ** ms)[:, None]
        for j in range(mmax):
            sel = np.flatnonzero(ms > j)
            part = tuple(b[:, sel] for b in blk) if sel.size < k else blk
            new, lp, neg = _join2(part, part, count)
            if sel.size < k:
                for b, nb in zip(blk, new):
                    b[:, sel] = nb
            else:
                blk = new
            mult = (2 ** (ms[sel] - 1 - j))[:, None]
            ldb[:, sel] += lp * mult
            if count:
                J0[:, sel] += (neg * mult).sum(axis=-1)
        ld += ldb.sum(axis=-1)
        K11, K12, K21, K22 = blk
        if dense:
            for bi, e in enumerate(end_blocks[d]):
                e = np.array(e)
                f = e + N_END
                K[:, :, e[:, None], e[None, :]] = K11[:, :, bi]
                K[:, :, e[:, None], f[None, :]] = K12[:, :, bi]
                K[:, :, f[:, None], e[None, :]] = K21[:, :, bi]
                K[:, :, f[:, None], f[None, :]] = K22[:, :, bi]
        else:
            full = np.concatenate([np.concatenate([K11, K12], axis=-1),
                                   np.concatenate([K21, K22], axis=-1)], axis=-2)
            K.append(full.reshape(n, k, -1))
    if not dense:
        K = np.concatenate(K, axis=-1)
    if count:
        return K, ld, J0
    return K, ld
