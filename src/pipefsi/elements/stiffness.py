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

import math
from collections.abc import Callable

import numpy as np

from ..state import END_DISPLACEMENTS, END_FORCE_SIGN, END_FORCES, N_END, N_STATE

__all__ = ["END_ORDER", "to_end_order", "stiffness_from_transfer", "join",
           "segment_stiffness", "MAX_PIECE_KL"]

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
    K[..., :n, :n] = a11 - a12 @ XA
    K[..., :n, n:] = -a12 @ XB
    K[..., n:, :n] = -b21 @ XA
    K[..., n:, n:] = b22 - b21 @ XB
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
