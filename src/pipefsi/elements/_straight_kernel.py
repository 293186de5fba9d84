"""numba version of the straight element's end stiffness (imported on first use).

The same closed forms as :func:`pipefsi.elements.straight.field_blocks`,
:mod:`pipefsi.elements.funcs` and the 2x2 halving of
:func:`pipefsi.elements.stiffness.block_segment_stiffness`, one frequency and
length at a time, so that a call costs microseconds instead of the
few milliseconds of the ~600 NumPy operations of the vectorised version
(which stays the reference: equal to rounding, tested).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

_jit = nb.njit(cache=True, error_model="numpy", nogil=True)

_SINHC = np.array([1.0 / math.factorial(2 * k + 1) for k in range(6)])
_FACT = np.array([1.0 / math.factorial(2 * k + 1) for k in range(16)])
_N_SERIES = 14


@_jit
def _cosh_sinhc(x):
    """``(cosh x, sinh(x) / x)`` from one complex exponential and one
    reciprocal (numba's complex ``cosh`` and ``sinh`` cost ~120 ns each, its
    ``exp`` ~20 ns); ``sinh x / x`` by its series for ``|x| < 0.1``, where
    ``e^x - e^-x`` would cancel.  The pieces keep ``|x| <= ~3``: no overflow."""
    e = np.exp(x)
    ei = 1.0 / e
    c = 0.5 * (e + ei)
    if abs(x) < 0.1:
        x2 = x * x
        acc = _SINHC[5] + 0j
        for i in range(4, -1, -1):
            acc = acc * x2 + _SINHC[i]
        return c, acc
    return c, 0.5 * (e - ei) / x


@_jit
def _sinhc(x):
    return _cosh_sinhc(x)[1]


@_jit
def _cosh(x):
    return _cosh_sinhc(x)[0]


@_jit
def _coefficients(s1, s2, r1, r2, h):
    """``(a0, a1, d0, d1)`` of ``expm(A h) = a0 I + a1 A + d0 A^2 + d1 A^3``
    for a block whose ``A^2`` has the eigenvalues ``s1, s2``
    (:func:`pipefsi.elements.funcs` ``c0``/``c1`` divided differences and
    the Cayley-Hamilton combination), sharing the square roots and
    exponentials between them.

    ``d0 = (cosh a - cosh b) / (s1 - s2)`` as ``h^2 / 2 sinhc(p) sinhc(q)``,
    ``p, q = (a +- b) / 2``, ``a = sqrt(s1) h``, ``b = sqrt(s2) h`` (no
    cancellation when ``s1 ~ s2``); ``d1 = (sinhc a - sinhc b) h^3 / (A - B)``,
    ``A = s1 h^2``, ``B = s2 h^2``, by its series where ``|A|, |B| <= 4``,
    and as ``(cosh p' sinhc q' - sinhc p' cosh q') h^3 / (2 a b')`` where
    ``A ~ B`` (``b' = +-b``, the sign putting ``a`` and ``b'`` on the same
    side).  ``r1, r2 = sqrt(s1), sqrt(s2)`` (per frequency: the caller
    takes them once for all lengths).
    """
    a = r1 * h
    b = r2 * h
    p = 0.5 * (a + b)
    q = 0.5 * (a - b)
    cp, sp = _cosh_sinhc(p)
    cq, sq = _cosh_sinhc(q)
    ca, sa = _cosh_sinhc(a)
    d0 = 0.5 * h * h * sp * sq
    A = s1 * h * h
    B = s2 * h * h
    big = max(abs(A), abs(B))
    if big <= 4.0:
        hh = 1.0 + 0j
        Bp = 1.0 + 0j
        acc = hh * _FACT[1]
        for k in range(2, _N_SERIES + 1):
            Bp = Bp * B
            hh = A * hh + Bp
            acc = acc + hh * _FACT[k]
        out = acc
    elif abs(A - B) >= 0.25 * big:
        out = (sa - _cosh_sinhc(b)[1]) / (A - B)
    elif (a * np.conj(b)).real < 0:          # b' = -b: p' = q, q' = p
        out = (cq * sp - sq * cp) / (-2 * a * b)
    else:
        out = (cp * sq - sp * cq) / (2 * a * b)
    d1 = h * h * h * out
    return ca - s1 * d0, h * sa - s1 * d1, d0, d1


@_jit
def _roots(sigma, pi):
    half = 0.5 * sigma
    d = np.sqrt(half * half - pi)
    if (np.conj(half) * d).real < 0:
        d = -d
    s1 = half + d
    s2 = pi / s1 if s1 != 0 else 0j
    return s1, s2


# 2x2 matrices as tuples (a00, a01, a10, a11): no allocation in compiled code

@_jit
def _mm(a, b):
    return (a[0] * b[0] + a[1] * b[2], a[0] * b[1] + a[1] * b[3],
            a[2] * b[0] + a[3] * b[2], a[2] * b[1] + a[3] * b[3])


@_jit
def _inv(a):
    det = a[0] * a[3] - a[1] * a[2]
    r = 1.0 / det if det != 0 else complex(np.inf, 0.0)
    return (a[3] * r, -a[1] * r, -a[2] * r, a[0] * r), det


@_jit
def _sym(a):
    m = 0.5 * (a[1] + a[2])
    return (a[0], m, m, a[3])


@_jit
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3])


@_jit
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3])


@_jit
def _neg(a):
    return (-a[0], -a[1], -a[2], -a[3])


@_jit
def _tr(a):
    return (a[0], a[2], a[1], a[3])


@_jit
def _flip(a):
    """``S a S`` for ``S = diag(1, -1)``."""
    return (a[0], -a[1], -a[2], a[3])


@_jit
def _neg2(a):
    ar00, ar01, ar10, ar11 = a[0].real, a[1].real, a[2].real, a[3].real
    det = ar00 * ar11 - ar01 * ar10
    if det < 0:
        return 1
    if ar00 < 0 or (ar00 == 0 and ar11 < 0):
        return 2
    return 0


@_jit
def _log(d):
    return np.log(d) if d != 0 else complex(-np.inf, 0.0)


@_jit
def _bending_field(a0, a1, d0, d1, c, e, mu, rho):
    """Blocks ``T11, T12, T22`` of ``expm(A h) = a0 I + a1 A + d0 A^2 + d1 A^3``
    for bending in the order ``(u, theta | F, M)``, ``A`` with
    ``A[0,1] = 1, A[0,2] = c = 1/kGA, A[1,3] = e = 1/EI, A[2,0] = -mu,
    A[3,1] = -rho, A[3,2] = -1`` (``mu = omega^2 m``, ``rho = omega^2 r``),
    from the closed forms of ``A^2`` and ``A^3``:

    ``A^2`` rows ``[-c mu, 0, 0, e], [0, -e rho, -e, 0], [0, -mu, -mu c, 0],
    [mu, 0, 0, -rho e]``; ``A^3`` rows ``[0, -c mu - e rho, -c^2 mu - e, 0],
    [e mu, 0, 0, -e^2 rho], [mu^2 c, 0, 0, -mu e], [0, mu + rho^2 e,
    mu c + rho e, 0]``.
    """
    T11 = (a0 - d0 * (c * mu), a1 - d1 * (c * mu + e * rho), d1 * (e * mu), a0 - d0 * (e * rho))
    T12 = (a1 * c - d1 * (c * c * mu + e), d0 * e, -(d0 * e), a1 * e - d1 * (e * e * rho))
    T22 = (a0 - d0 * (mu * c), -(d1 * (mu * e)), d1 * (mu * c + rho * e) - a1,
           a0 - d0 * (rho * e))
    return T11, T12, T22


@_jit
def _axial_field(a0, a1, d0, d1, Cb, Mb):
    """Blocks ``T11, T12, T22`` of ``expm(A h)`` for ``A = [[0, C], [M, 0]]``
    (2x2 blocks): ``A^2 = diag(C M, M C)``, ``A^3 = [[0, C M C], [M C M, 0]]``."""
    CM = _mm(Cb, Mb)
    MC = _mm(Mb, Cb)
    CMC = _mm(CM, Cb)
    T11 = (a0 + d0 * CM[0], d0 * CM[1], d0 * CM[2], a0 + d0 * CM[3])
    T12 = (a1 * Cb[0] + d1 * CMC[0], a1 * Cb[1] + d1 * CMC[1], a1 * Cb[2] + d1 * CMC[2],
           a1 * Cb[3] + d1 * CMC[3])
    T22 = (a0 + d0 * MC[0], d0 * MC[1], d0 * MC[2], a0 + d0 * MC[3])
    return T11, T12, T22


@_jit
def _block2(T11, T12, T22, m, count, logdet):
    """End blocks (K11, K12, K21, K22), ``log D`` (0 unless ``logdet``) and
    clamped count of a 4x4-state block over ``2^m`` pieces, from the
    blocks ``T11, T12, T22`` of one piece's field matrix."""
    iT, det = _inv(T12)
    K11 = _sym(_mm(iT, T11))
    K22 = _sym(_mm(T22, iT))
    K12 = _neg(iT)
    K21 = _tr(K12)
    ld = _log(det) * 2.0 ** m if logdet else 0j
    neg = 0
    for j in range(m):
        pv = _add(K22, K11)
        ip, det = _inv(pv)
        mult = 2 ** (m - 1 - j)
        if count:
            neg += _neg2(pv) * mult
        XA = _mm(ip, K21)
        XB = _mm(ip, K12)
        K12n = _neg(_mm(K12, XB))
        K11 = _sym(_sub(K11, _mm(K12, XA)))
        K22 = _sym(_sub(K22, _mm(K21, XB)))
        K12 = K12n
        K21 = _tr(K12n)
        if logdet:
            ld += _log(det) * float(mult)
    return K11, K12, K21, K22, ld, neg


@_jit
def _put2(out, f, i, o, K11, K12, K21, K22):
    for r in range(2):
        for c in range(2):
            out[f, i, o + r * 4 + c] = K11[2 * r + c]
            out[f, i, o + r * 4 + 2 + c] = K12[2 * r + c]
            out[f, i, o + (2 + r) * 4 + c] = K21[2 * r + c]
            out[f, i, o + (2 + r) * 4 + 2 + c] = K22[2 * r + c]


@_jit
def straight_stiffness(omega, rho_v, props, lengths, ms, count, logdet, K, ld, J0):
    """End-stiffness nonzeros ``K (n, k, 52)``, ``log D`` ``(n, k)`` and the
    clamped counts ``J0 (n, k)`` of straight segments (in place).

    ``props`` (n, 12) = (Af, EI, kGA, GJ, m, r, rhoJ, EA, alpha, inv_Ke,
    m_axial, rho_f) as complex at each frequency (a viscoelastic wall's
    moduli vary with it; one row broadcasts to every frequency); ``rho_v``
    the liquid's effective density per frequency; ``lengths`` and ``ms``
    the segments and their halvings.  ``ld`` is 0 unless ``logdet`` (a
    complex logarithm per block and halving: a good part of the cost).
    """
    for f in range(omega.shape[0]):
        pr = props[min(f, props.shape[0] - 1)]
        Af, EI, kGA, GJ = pr[0], pr[1], pr[2], pr[3]
        mm, rr, rhoJ, EA = pr[4], pr[5], pr[6], pr[7]
        al, iK, m_ax, rho_f = pr[8], pr[9], pr[10], pr[11]
        w2 = omega[f] * omega[f]
        # bending (u, theta | F, M) in the first plane; the second plane's
        # system matrix is S A S, S = diag(1, -1, 1, -1) (the signs of the
        # rotation and the moment), so its end blocks are those of the first
        # with the off-diagonal signs flipped (exactly: a negation commutes
        # with rounding), and its log D and clamped count are the same
        c = 1.0 / kGA
        e = 1.0 / EI
        mu = w2 * mm
        rho = w2 * rr
        bs1, bs2 = _roots(-w2 * (rr / EI + mm / kGA), -(w2 * mm / EI) * (1.0 - w2 * rr / kGA))
        # axial (uz, zeta | Fz, -P): A = [[0, C], [M, 0]]; the sign of P
        # flips row/column 3
        C00 = 1.0 / EA
        C01 = Af / EA - al
        C10 = al - Af / EA
        C11 = Af * (2.0 * al - iK - Af / EA)
        M00, M01, M10, M11 = m_ax, rho_f, -rho_f, -rho_v[f] / Af
        Cb = (C00, -C01, C10, -C11)
        Mb = (-w2 * M00, -w2 * M01, w2 * M10, w2 * M11)
        CM00 = C00 * M00 + C01 * M10
        CM01 = C00 * M01 + C01 * M11
        CM10 = C10 * M00 + C11 * M10
        CM11 = C10 * M01 + C11 * M11
        as1, as2 = _roots(-w2 * (CM00 + CM11), w2 * w2 * (CM00 * CM11 - CM01 * CM10))
        # the square roots of every block's eigenvalues, once for all lengths
        br1, br2, ar1, ar2 = np.sqrt(bs1), np.sqrt(bs2), np.sqrt(as1), np.sqrt(as2)
        s = -w2 * rhoJ / GJ
        sr = np.sqrt(s)
        for i in range(lengths.shape[0]):
            m = ms[i]
            h = lengths[i] / 2.0 ** m
            a0, a1, d0, d1 = _coefficients(bs1, bs2, br1, br2, h)
            T11, T12, T22 = _bending_field(a0, a1, d0, d1, c, e, mu, rho)
            K11, K12, K21, K22, lb, nb_ = _block2(T11, T12, T22, m, count, logdet)
            _put2(K, f, i, 0, K11, K12, K21, K22)
            _put2(K, f, i, 16, _flip(K11), _flip(K12), _flip(K21), _flip(K22))
            tot = 2.0 * lb
            neg = 2 * nb_
            a0, a1, d0, d1 = _coefficients(as1, as2, ar1, ar2, h)
            T11, T12, T22 = _axial_field(a0, a1, d0, d1, Cb, Mb)
            K11, K12, K21, K22, lb, nb_ = _block2(T11, T12, T22, m, count, logdet)
            _put2(K, f, i, 32, K11, K12, K21, K22)
            tot += lb
            neg += nb_
            # torsion (rz | Mz): T = c0(s) I + c1(s) A, A = [[0, 1/GJ], [-w2 rhoJ, 0]]
            r1 = sr * h
            a0, sc = _cosh_sinhc(r1)
            a1 = h * sc
            T11, T12, T21, T22 = a0, a1 / GJ, -a1 * w2 * rhoJ, a0
            iT = 1.0 / T12 if T12 != 0 else complex(np.inf, 0.0)
            k11, k22, k12 = iT * T11, T22 * iT, -iT
            k21 = k12
            lt = _log(T12) * 2.0 ** m if logdet else 0j
            for j in range(m):
                pv = k22 + k11
                ip = 1.0 / pv if pv != 0 else complex(np.inf, 0.0)
                if count and pv.real < 0:
                    neg += 2 ** (m - 1 - j)
                XA = ip * k21
                XB = ip * k12
                k12n = -k12 * XB
                k11 = k11 - k12 * XA
                k22 = k22 - k21 * XB
                k12 = k12n
                k21 = k12n
                if logdet:
                    lt += _log(pv) * 2.0 ** (m - 1 - j)
            K[f, i, 48] = k11
            K[f, i, 49] = k12
            K[f, i, 50] = k21
            K[f, i, 51] = k22
            ld[f, i] = tot + lt
            J0[f, i] = neg
