"""Entire functions behind the closed-form field matrices.

Every block ``A`` of a straight section (docs/theory.md#field-equations) has an even
characteristic polynomial, ``det(lambda I - A) = q(lambda^2)`` with ``q`` of
degree 1 (torsion) or 2 (axial, lateral).  Then, exactly,

    expm(A l) = c0(A^2) + A c1(A^2),  c0(s) = cosh(sqrt(s) l),
                                      c1(s) = sinh(sqrt(s) l) / sqrt(s),

and ``q(A^2) = 0`` (Cayley-Hamilton) turns each matrix function into its
Newton interpolant on the roots ``s1, s2`` of ``q``:

    c(A^2) = c(s1) I + c[s1, s2] (A^2 - s1 I).

``c0, c1`` and their divided differences ``c[s1, s2]`` are entire in
``s1, s2`` and symmetric, so the field matrix is an entire function of
``omega`` (no branch of the square root matters), which keeps the global
matrix holomorphic for the contour eigensolver.  They are evaluated here
without cancellation for coincident roots (equal wave speeds) and ``omega -> 0``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["sinhc", "c0", "c1", "c0_dd", "c1_dd", "quadratic_roots", "even_expm"]

# sinhc series terms 1/(2k+1)!, k = 0..5; used for |x| < 0.1 (next term
# x^12/13! < 1.7e-22 there, far below rounding).
_SINHC_SERIES = [1.0 / math.factorial(2 * k + 1) for k in range(6)]


def sinhc(x: np.ndarray) -> np.ndarray:
    """``sinh(x)/x`` for complex arrays, 1 at ``x = 0``."""
    x = np.asarray(x, dtype=complex)
    out = np.empty_like(x)
    small = np.abs(x) < 0.1
    xs = x[small]
    x2 = xs * xs
    acc = np.full_like(xs, _SINHC_SERIES[-1])
    for coef in reversed(_SINHC_SERIES[:-1]):
        acc = acc * x2 + coef
    out[small] = acc
    xb = x[~small]
    out[~small] = np.sinh(xb) / xb
    return out


def c0(s: np.ndarray, l: float | np.ndarray) -> np.ndarray:
    """``cosh(sqrt(s) l)``."""
    return np.cosh(np.sqrt(np.asarray(s, dtype=complex)) * l)


def c1(s: np.ndarray, l: float | np.ndarray) -> np.ndarray:
    """``sinh(sqrt(s) l) / sqrt(s)`` (``= l`` at ``s = 0``)."""
    return l * sinhc(np.sqrt(np.asarray(s, dtype=complex)) * l)


def c0_dd(s1: np.ndarray, s2: np.ndarray, l: float | np.ndarray) -> np.ndarray:
    """Divided difference ``(c0(s1) - c0(s2)) / (s1 - s2)``, exact at ``s1 = s2``.

    Uses ``cosh a - cosh b = 2 sinh p sinh q``, ``a^2 - b^2 = 4 p q`` with
    ``p, q = (a +- b)/2``: the result ``(l^2/2) sinhc(p) sinhc(q)``.
    """
    a = np.sqrt(np.asarray(s1, dtype=complex)) * l
    b = np.sqrt(np.asarray(s2, dtype=complex)) * l
    return 0.5 * l * l * sinhc(0.5 * (a + b)) * sinhc(0.5 * (a - b))


_N_SERIES = 14  # terms of the small-argument series of D (see c1_dd)


def c1_dd(s1: np.ndarray, s2: np.ndarray, l: float | np.ndarray) -> np.ndarray:
    """Divided difference ``(c1(s1) - c1(s2)) / (s1 - s2)``, exact at ``s1 = s2``.

    ``c1[s1, s2] = l^3 D(a^2, b^2)`` with ``D = (sinhc a - sinhc b)/(a^2 - b^2)``,
    ``a = sqrt(s1) l``, ``b = sqrt(s2) l``, evaluated in three regimes:

    * ``max |a|^2 <= 4``: power series ``sum_k h_{k-1}(a^2, b^2) / (2k+1)!``
      (``h_j`` complete homogeneous polynomials, ``|h_{k-1}| <= k 4^(k-1)``);
      14 terms leave a remainder below ``15 * 4^14 / 31! < 1e-24``, far
      below the rounding of the leading term ``1/6``;
    * roots well apart, ``|a^2 - b^2| >= max|.|/4``: the quotient directly;
    * close roots: ``D = (cosh p sinhc q - sinhc p cosh q) / (2 a b)``,
      ``p, q = (a +- b)/2`` with the branch of ``b`` taken next to ``a``.
    """
    s1 = np.asarray(s1, dtype=complex)
    s2 = np.asarray(s2, dtype=complex)
    A, B = np.broadcast_arrays(s1 * l * l, s2 * l * l)
    A = A.astype(complex)
    B = B.astype(complex)
    out = np.empty(A.shape, dtype=complex)
    big = np.maximum(np.abs(A), np.abs(B))
    small = big <= 4.0
    if np.any(small):
        As, Bs = A[small], B[small]
        h = np.ones_like(As)          # h_0
        Bp = np.ones_like(As)         # B^j
        acc = h / math.factorial(3)
        for k in range(2, _N_SERIES + 1):
            Bp = Bp * Bs
            h = As * h + Bp           # h_{k-1}
            acc = acc + h / math.factorial(2 * k + 1)
        out[small] = acc
    apart = ~small & (np.abs(A - B) >= 0.25 * big)
    if np.any(apart):
        a = np.sqrt(A[apart])
        b = np.sqrt(B[apart])
        out[apart] = (sinhc(a) - sinhc(b)) / (A[apart] - B[apart])
    close = ~small & ~apart
    if np.any(close):
        a = np.sqrt(A[close])
        b = np.sqrt(B[close])
        b = np.where((a * np.conj(b)).real >= 0, b, -b)
        p = 0.5 * (a + b)
        q = 0.5 * (a - b)
        out[close] = (np.cosh(p) * sinhc(q) - sinhc(p) * np.cosh(q)) / (2 * a * b)
    l3 = np.asarray(l, dtype=float) ** 3
    return l3 * out


def quadratic_roots(sigma: np.ndarray, pi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roots of ``s^2 - sigma s + pi = 0`` without cancellation.

    The larger root comes from ``sigma/2 + sqrt(sigma^2/4 - pi)`` with the
    sign of the square root aligned with ``sigma``; the other is ``pi / s1``
    (0 when both vanish).
    """
    sigma = np.asarray(sigma, dtype=complex)
    pi = np.asarray(pi, dtype=complex)
    half = 0.5 * sigma
    d = np.sqrt(half * half - pi)
    d = np.where((np.conj(half) * d).real >= 0, d, -d)
    s1 = half + d
    nz = s1 != 0
    s2 = np.zeros_like(s1)
    np.divide(pi, s1, out=s2, where=nz)
    return s1, s2


def even_expm(A: np.ndarray, s1: np.ndarray, s2: np.ndarray, l: float | np.ndarray) -> np.ndarray:
    """``expm(A l)`` for stacked ``(n, k, k)`` blocks with ``q(A^2) = 0``.

    Parameters
    ----------
    A : (n, k, k) complex array
        Stacked block matrices.
    s1, s2 : (n,) complex arrays
        Roots of ``q`` (eigenvalues of ``A^2``); pass ``s2 = s1`` for a block
        with ``A^2 = s1 I`` (torsion).
    l : float or (n,) array
        Length [m].
    """
    n, k, _ = A.shape
    eye = np.eye(k)
    A2m = A @ A - s1[:, None, None] * eye
    l_arr = np.broadcast_to(np.asarray(l, dtype=float), (n,))
    g = c0(s1, l_arr)[:, None, None] * eye + c0_dd(s1, s2, l_arr)[:, None, None] * A2m
    h = c1(s1, l_arr)[:, None, None] * eye + c1_dd(s1, s2, l_arr)[:, None, None] * A2m
    return g + A @ h
