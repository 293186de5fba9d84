"""numba version of the straight element's end stiffness (imported on first use).

The same closed forms as :func:`pipefsi.elements.straight.field_blocks`,
:mod:`pipefsi.elements.funcs` and the 2x2 halving of
:func:`pipefsi.elements.stiffness.block_segment_stiffness` (which stay the
reference: equal to rounding, tested), evaluated for eight frequencies at a
time: each complex quantity is a pair ``(re, im)`` of eight-lane SIMD values
(:mod:`pipefsi.solve._simd`), one lane per frequency.

The arithmetic repeats numba's scalar complex arithmetic operation by
operation (CPython's product and quotient, IEEE rounding with no fused
multiply-add).  Where the scalar evaluation branches (a series for small
arguments, the guards of a zero divisor, the forms for nearly equal roots),
every side that some lane needs is evaluated and each lane takes its own;
the comparisons of moduli are made on squared moduli.  The complex
exponential and square root are vector forms after the C library's
algorithms (FreeBSD msun's ``exp``, ``sin`` and ``cos``; NumPy's complex
square root with ``hypot(a, b) = sqrt(a^2 + b^2)``), within 2.5 eps of the
modulus of numba's scalar functions (tested), which take any lane outside
their ranges.  So a frequency's result never depends on the other
frequencies of its group (tested), and the whole is 3x the scalar kernel
it replaced on one segment length (measured).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..solve._simd import (WIDTH, vabs, vcopysign, vfloor, vhmax, vlane, vpow2, vrint, vsel_ge,
                           vsel_le, vsel_lt, vsel_ne, vset, vsplat, vsqrt, vzero, xadd, xdiv,
                           xmul, xneg, xsub)

_jit = nb.njit(cache=True, error_model="numpy", nogil=True)

#: SHA-256 of ``solve/_simd.py``: numba keys this module's cache on this
#: file only, so a change to the vector intrinsics must change this file too
#: (tests/test_kernel.py checks the hash)
SIMD_SOURCE_SHA256 = "887e4d0d2c4ace9b9f119855e454a77d49358554d24519abae21dd1ba5af763b"

_SINHC = np.array([1.0 / math.factorial(2 * k + 1) for k in range(6)])
_FACT = np.array([1.0 / math.factorial(2 * k + 1) for k in range(16)])
_N_SERIES = 14


# ---------------------------------------------------------------- complex lanes
# A complex lane value is a tuple (re, im) of vec8.  Each operation repeats
# numba's scalar one (a float operand is a complex with a +0 imaginary part,
# as numba converts it).

@_jit
def _real(x):
    """The float ``x`` in every lane, as a complex (``+0`` imaginary part)."""
    return vsplat(x), vzero()


@_jit
def _add(a, b):
    return xadd(a[0], b[0]), xadd(a[1], b[1])


@_jit
def _sub(a, b):
    return xsub(a[0], b[0]), xsub(a[1], b[1])


@_jit
def _neg(a):
    return xneg(a[0]), xneg(a[1])


@_jit
def _mul(a, b):
    """CPython's product ``(ac - bd) + (ad + bc) j``."""
    return (xsub(xmul(a[0], b[0]), xmul(a[1], b[1])),
            xadd(xmul(a[0], b[1]), xmul(a[1], b[0])))


@_jit
def _div(a, b):
    """CPython's quotient (Smith's algorithm), the two branches as one: with
    ``(P, Q)`` = ``(b.re, b.im)`` where ``|b.re| >= |b.im|``, else swapped
    (and ``a`` likewise), ``ratio = Q / P``, ``denom = P + Q ratio`` and the
    same sums and differences as each branch (IEEE sums and products
    commute)."""
    first = vsel_ge(vabs(b[0]), vabs(b[1]), vsplat(1.0), vsplat(-1.0))
    one = vsplat(1.0)
    P = vsel_ge(first, one, b[0], b[1])
    Q = vsel_ge(first, one, b[1], b[0])
    X = vsel_ge(first, one, a[0], a[1])
    Y = vsel_ge(first, one, a[1], a[0])
    ratio = xdiv(Q, P)
    denom = xadd(P, xmul(Q, ratio))
    xr = xmul(X, ratio)
    return (xdiv(xadd(X, xmul(Y, ratio)), denom),
            xdiv(vsel_ge(first, one, xsub(Y, xr), xsub(xr, Y)), denom))


@_jit
def _where_nonzero(z, a, b):
    """Lane-wise ``a if z != 0 else b`` (complex ``z``; NaN counts as nonzero)."""
    zero = vzero()
    return (vsel_ne(z[0], zero, a[0], vsel_ne(z[1], zero, a[0], b[0])),
            vsel_ne(z[0], zero, a[1], vsel_ne(z[1], zero, a[1], b[1])))


@_jit
def _where(cond_lt_a, cond_lt_b, a, b):
    """Lane-wise ``a if cond_lt_a < cond_lt_b else b``."""
    return vsel_lt(cond_lt_a, cond_lt_b, a[0], b[0]), vsel_lt(cond_lt_a, cond_lt_b, a[1], b[1])


@_jit
def _abs2(z):
    """``|z|^2`` (for comparisons only)."""
    return xadd(xmul(z[0], z[0]), xmul(z[1], z[1]))


@_jit
def _any_lt(a, b):
    """Whether ``a < b`` in some lane."""
    return vhmax(vsel_lt(a, b, vsplat(1.0), vzero())) > 0.0


@_jit
def _all_lt(a, b):
    """Whether ``a < b`` in every lane (false where a lane is NaN)."""
    return vhmax(vsel_lt(a, b, vzero(), vsplat(1.0))) == 0.0


# The exponential and the sine and cosine of a real lane value after FreeBSD
# msun (e_exp.c; the reduction by pi/2 of e_rem_pio2.c's medium range, always
# with its second round and without the tail of the reduced argument;
# k_sin.c, k_cos.c; sin x = x below 2^-26), in exact IEEE lane operations:
# the complex exponential is within 2.5 eps of |exp z| of numba's (tested).
_LN2_HI, _LN2_LO, _INV_LN2 = 6.93147180369123816490e-01, 1.90821492927058770002e-10, \
    1.44269504088896338700e+00
_P1, _P2, _P3, _P4, _P5 = (1.66666666666666019037e-01, -2.77777777770155933842e-03,
                           6.61375632143793436117e-05, -1.65339022054652515390e-06,
                           4.13813679705723846039e-08)
_INV_PIO2, _PIO2_1, _PIO2_2, _PIO2_2T = (6.36619772367581382433e-01, 1.57079632673412561417e+00,
                                         6.07710050630396597660e-11, 2.02226624879595063154e-21)
_S1, _S2, _S3, _S4, _S5, _S6 = (-1.66666666666666324348e-01, 8.33333333332248946124e-03,
                                -1.98412698298579493134e-04, 2.75573137070700676789e-06,
                                -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_C1, _C2, _C3, _C4, _C5, _C6 = (4.16666666666666019037e-02, -1.38888888888741095749e-03,
                                2.48015872894767294178e-05, -2.75573143513906633035e-07,
                                2.08757232129817482790e-09, -1.13596475577881948265e-11)
#: the vector forms' ranges (|re| <= 700: no overflow of 2^k; |im| <= 1e5: the
#: multiples of pi/2 exact); a lane outside takes numba's scalar function
_EXP_MAX, _TRIG_MAX = 700.0, 1e5


@_jit
def _vexp(x):
    """``exp`` of real lanes within ``|x| <= 700`` (msun e_exp.c); a lane
    outside (NaN included) is clamped first, so that ``2^k`` is formed from
    an integer in range (its value is then meaningless: the caller replaces
    it)."""
    x = vsel_lt(x, vsplat(_EXP_MAX), x, vsplat(_EXP_MAX))
    x = vsel_lt(vsplat(-_EXP_MAX), x, x, vsplat(-_EXP_MAX))
    k = vrint(xmul(x, vsplat(_INV_LN2)))
    hi = xsub(x, xmul(k, vsplat(_LN2_HI)))
    lo = xmul(k, vsplat(_LN2_LO))
    r = xsub(hi, lo)
    t = xmul(r, r)
    c = xsub(r, xmul(t, xadd(vsplat(_P1), xmul(t, xadd(vsplat(_P2), xmul(t, xadd(
        vsplat(_P3), xmul(t, xadd(vsplat(_P4), xmul(t, vsplat(_P5)))))))))))
    y = xsub(vsplat(1.0), xsub(xsub(lo, xdiv(xmul(r, c), xsub(vsplat(2.0), c))), hi))
    return xmul(y, vpow2(k))


@_jit
def _vsincos(x):
    """``(sin x, cos x)`` of real lanes within ``|x| <= 1e5`` (msun: the
    reduction by pi/2 in two rounds, the kernels on ``|r| <= pi/4``)."""
    fn = vrint(xmul(x, vsplat(_INV_PIO2)))
    t = xsub(x, xmul(fn, vsplat(_PIO2_1)))
    w = xmul(fn, vsplat(_PIO2_2))
    r = xsub(t, w)
    w = xsub(xmul(fn, vsplat(_PIO2_2T)), xsub(xsub(t, r), w))
    r = xsub(r, w)
    z = xmul(r, r)
    zz = xmul(z, z)
    sr = xadd(xadd(vsplat(_S2), xmul(z, xadd(vsplat(_S3), xmul(z, vsplat(_S4))))),
              xmul(xmul(z, zz), xadd(vsplat(_S5), xmul(z, vsplat(_S6)))))
    s = xadd(r, xmul(xmul(z, r), xadd(vsplat(_S1), xmul(z, sr))))
    cr = xadd(xmul(z, xadd(vsplat(_C1), xmul(z, xadd(vsplat(_C2), xmul(z, vsplat(_C3)))))),
              xmul(xmul(zz, zz),
                   xadd(vsplat(_C4), xmul(z, xadd(vsplat(_C5), xmul(z, vsplat(_C6)))))))
    hz = xmul(vsplat(0.5), z)
    w = xsub(vsplat(1.0), hz)
    c = xadd(w, xadd(xsub(xsub(vsplat(1.0), w), hz), xmul(z, cr)))
    q = xsub(fn, xmul(vsplat(4.0), vfloor(xmul(fn, vsplat(0.25)))))          # quadrant 0..3
    ns, nc = xneg(s), xneg(c)
    sin = vsel_lt(q, vsplat(0.5), s, vsel_lt(q, vsplat(1.5), c, vsel_lt(q, vsplat(2.5), ns, nc)))
    cos = vsel_lt(q, vsplat(0.5), c, vsel_lt(q, vsplat(1.5), ns, vsel_lt(q, vsplat(2.5), nc, s)))
    # |x| < 2^-26: (x, 1), as msun (the reduction would turn -0 into +0)
    tiny = vsplat(2.0 ** -26)
    return vsel_lt(vabs(x), tiny, x, sin), vsel_lt(vabs(x), tiny, vsplat(1.0), cos)


@_jit
def _exp(z):
    """Complex ``exp`` lane-wise, ``e^re (cos im, sin im)`` as numba's; a
    lane outside the vector ranges (or not finite) by numba's scalar
    function."""
    re, im = z
    r = _vexp(re)
    s, c = _vsincos(im)
    out_r, out_i = xmul(r, c), xmul(r, s)
    one, zero = vsplat(1.0), vzero()
    bad = vsel_le(vabs(re), vsplat(_EXP_MAX), vsel_le(vabs(im), vsplat(_TRIG_MAX), zero, one), one)
    return _scalar_lanes(re, im, bad, out_r, out_i, False)


@_jit
def _sqrt(z):
    """Principal square root lane-wise, by numba's algorithm (NumPy's
    ``npy_csqrt``) with ``hypot(a, b)`` as ``sqrt(a^2 + b^2)``; a lane whose
    larger part is outside ``[1e-150, 1e150]`` (the squares would under- or
    overflow) and not zero, or not finite, by numba's scalar function."""
    a, b = z
    h = vsqrt(xadd(xmul(a, a), xmul(b, b)))
    aa = vabs(a)
    t = vsqrt(xmul(xadd(aa, h), vsplat(0.5)))
    two_t = xmul(vsplat(2.0), t)
    zero = vzero()
    pos = vsel_ge(a, zero, vsplat(1.0), zero)                       # a >= 0 (also -0.0)
    re = vsel_lt(zero, pos, t, xdiv(vabs(b), two_t))
    im = vsel_lt(zero, pos, xdiv(b, two_t), vcopysign(t, b))
    m = vsel_lt(aa, vabs(b), vabs(b), aa)
    nil = vsel_ne(m, zero, zero, vsplat(1.0))                       # a == b == 0
    re = vsel_lt(zero, nil, zero, re)                               # (|b|, b) = (0, b)
    im = vsel_lt(zero, nil, b, im)
    bad = vsel_le(m, vsplat(1e150), vsel_le(vsplat(1e-150), m, zero, vsel_lt(zero, nil, zero,
                                                                         vsplat(1.0))),
                  vsplat(1.0))
    bad = vsel_ne(h, h, vsplat(1.0), bad)           # a NaN part (m may hide it)
    return _scalar_lanes(a, b, bad, re, im, True)


@_jit
def _scalar_lanes(re, im, bad, out_r, out_i, sqrt):
    """``(out_r, out_i)`` with each lane where ``bad > 0`` replaced by numba's
    scalar ``np.sqrt`` (if ``sqrt``) or ``np.exp`` of ``re + im j``."""
    if vhmax(bad) > 0.0:
        for lane in range(WIDTH):
            if vlane(bad, lane) > 0.0:
                z = complex(vlane(re, lane), vlane(im, lane))
                e = np.sqrt(z) if sqrt else np.exp(z)
                out_r = vset(out_r, lane, e.real)
                out_i = vset(out_i, lane, e.imag)
    return out_r, out_i


@_jit
def _lane(z, lane):
    return complex(vlane(z[0], lane), vlane(z[1], lane))


@_jit
def _inf_if_zero(z, w):
    """``w`` where ``z != 0``, else ``inf + 0j`` (the kernels' guarded ``1 / z``)."""
    return _where_nonzero(z, w, (vsplat(np.inf), vzero()))


# ---------------------------------------------------------------- closed forms

@_jit
def _cosh_sinhc(x):
    """``(cosh x, sinh(x) / x)`` from one complex exponential and one
    reciprocal; ``sinh x / x`` by its series for ``|x| < 0.1``, where
    ``e^x - e^-x`` would cancel.  The pieces keep ``|x| <= ~3``: no overflow."""
    e = _exp(x)
    ei = _div(_real(1.0), e)
    c = _mul(_real(0.5), _add(e, ei))
    m2 = _abs2(x)
    small = vsplat(0.01)                                  # |x|^2 < 0.01: the series
    acc = c
    if _any_lt(m2, small):
        x2 = _mul(x, x)
        acc = _add(_real(_SINHC[5]), _real(0.0))
        for i in range(4, -1, -1):
            acc = _add(_mul(acc, x2), _real(_SINHC[i]))
    direct = acc
    if not _all_lt(m2, small):
        direct = _div(_mul(_real(0.5), _sub(e, ei)), x)
    return c, _where(m2, small, acc, direct)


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
    takes them once for all lengths); ``h`` a float.
    """
    hc = _real(h)
    a = _mul(r1, hc)
    b = _mul(r2, hc)
    p = _mul(_real(0.5), _add(a, b))
    q = _mul(_real(0.5), _sub(a, b))
    cp, sp = _cosh_sinhc(p)
    cq, sq = _cosh_sinhc(q)
    ca, sa = _cosh_sinhc(a)
    d0 = _mul(_mul(_real(0.5 * h * h), sp), sq)
    A = _mul(_mul(s1, hc), hc)
    B = _mul(_mul(s2, hc), hc)
    a2 = _abs2(A)
    b2 = _abs2(B)
    big2 = vsel_lt(a2, b2, b2, a2)                 # max(|A|, |B|)^2
    series = vsel_le(big2, vsplat(16.0), vsplat(-1.0), vsplat(1.0))          # < 0: series
    apart = vsel_ge(_abs2(_sub(A, B)), xmul(vsplat(0.0625), big2), vsplat(-1.0), vsplat(1.0))
    zero = vzero()
    out = (zero, zero)
    if _any_lt(series, zero):
        hh = _real(1.0)
        Bp = _real(1.0)
        acc = _mul(hh, _real(_FACT[1]))
        for k in range(2, _N_SERIES + 1):
            Bp = _mul(Bp, B)
            hh = _add(_mul(A, hh), Bp)
            acc = _add(acc, _mul(hh, _real(_FACT[k])))
        out = acc
    if _any_lt(zero, series):
        rest = (zero, zero)
        if _any_lt(apart, zero):
            rest = _div(_sub(sa, _cosh_sinhc(b)[1]), _sub(A, B))
        if _any_lt(zero, apart):
            # b' = -b: p' = q, q' = p, where Re(a conj b) < 0
            re_ab = xsub(xmul(a[0], b[0]), xmul(a[1], xneg(b[1])))
            flip = _div(_sub(_mul(cq, sp), _mul(sq, cp)), _mul(_mul(_real(-2.0), a), b))
            same = _div(_sub(_mul(cp, sq), _mul(sp, cq)), _mul(_mul(_real(2.0), a), b))
            near = _where(re_ab, zero, flip, same)
            rest = _where(apart, zero, rest, near)
        out = _where(series, zero, out, rest)
    d1 = _mul(_real(h * h * h), out)
    return (_sub(ca, _mul(s1, d0)), _sub(_mul(hc, sa), _mul(s1, d1)), d0, d1)


@_jit
def _roots(sigma, pi):
    """The roots ``s1, s2`` of ``s^2 - sigma s + pi`` (``s1`` the larger, by
    the sign of the discriminant's root; ``s2 = pi / s1``)."""
    half = _mul(_real(0.5), sigma)
    d = _sqrt(_sub(_mul(half, half), pi))
    re = xsub(xmul(half[0], d[0]), xmul(xneg(half[1]), d[1]))      # Re(conj(half) d)
    d = _where(re, vzero(), _neg(d), d)
    s1 = _add(half, d)
    s2 = _where_nonzero(s1, _div(pi, s1), _real(0.0))
    return s1, s2


# 2x2 matrices of complex lanes as tuples (a00, a01, a10, a11)

@_jit
def _mm(a, b):
    return (_add(_mul(a[0], b[0]), _mul(a[1], b[2])), _add(_mul(a[0], b[1]), _mul(a[1], b[3])),
            _add(_mul(a[2], b[0]), _mul(a[3], b[2])), _add(_mul(a[2], b[1]), _mul(a[3], b[3])))


@_jit
def _inv(a):
    det = _sub(_mul(a[0], a[3]), _mul(a[1], a[2]))
    r = _inf_if_zero(det, _div(_real(1.0), det))
    return (_mul(a[3], r), _mul(_neg(a[1]), r), _mul(_neg(a[2]), r), _mul(a[0], r)), det


@_jit
def _sym(a):
    m = _mul(_real(0.5), _add(a[1], a[2]))
    return (a[0], m, m, a[3])


@_jit
def _madd(a, b):
    return (_add(a[0], b[0]), _add(a[1], b[1]), _add(a[2], b[2]), _add(a[3], b[3]))


@_jit
def _msub(a, b):
    return (_sub(a[0], b[0]), _sub(a[1], b[1]), _sub(a[2], b[2]), _sub(a[3], b[3]))


@_jit
def _mneg(a):
    return (_neg(a[0]), _neg(a[1]), _neg(a[2]), _neg(a[3]))


@_jit
def _tr(a):
    return (a[0], a[2], a[1], a[3])


@_jit
def _flip(a):
    """``S a S`` for ``S = diag(1, -1)``."""
    return (a[0], _neg(a[1]), _neg(a[2]), a[3])


@_jit
def _neg2(a00, a01, a10, a11):
    """Negative eigenvalues (0, 1 or 2) of the real part of a symmetric 2x2."""
    det = a00 * a11 - a01 * a10
    if det < 0:
        return 1
    if a00 < 0 or (a00 == 0 and a11 < 0):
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
    cmu = _mul(c, mu)
    erho = _mul(e, rho)
    emu = _mul(e, mu)
    T11 = (_sub(a0, _mul(d0, cmu)), _sub(a1, _mul(d1, _add(cmu, erho))), _mul(d1, emu),
           _sub(a0, _mul(d0, erho)))
    de = _mul(d0, e)
    T12 = (_sub(_mul(a1, c), _mul(d1, _add(_mul(_mul(c, c), mu), e))), de, _neg(de),
           _sub(_mul(a1, e), _mul(d1, _mul(_mul(e, e), rho))))
    T22 = (_sub(a0, _mul(d0, cmu)), _neg(_mul(d1, emu)), _sub(_mul(d1, _add(cmu, erho)), a1),
           _sub(a0, _mul(d0, erho)))
    return T11, T12, T22


@_jit
def _axial_field(a0, a1, d0, d1, Cb, Mb):
    """Blocks ``T11, T12, T22`` of ``expm(A h)`` for ``A = [[0, C], [M, 0]]``
    (2x2 blocks): ``A^2 = diag(C M, M C)``, ``A^3 = [[0, C M C], [M C M, 0]]``."""
    CM = _mm(Cb, Mb)
    MC = _mm(Mb, Cb)
    CMC = _mm(CM, Cb)
    T11 = (_add(a0, _mul(d0, CM[0])), _mul(d0, CM[1]), _mul(d0, CM[2]), _add(a0, _mul(d0, CM[3])))
    T12 = (_add(_mul(a1, Cb[0]), _mul(d1, CMC[0])), _add(_mul(a1, Cb[1]), _mul(d1, CMC[1])),
           _add(_mul(a1, Cb[2]), _mul(d1, CMC[2])), _add(_mul(a1, Cb[3]), _mul(d1, CMC[3])))
    T22 = (_add(a0, _mul(d0, MC[0])), _mul(d0, MC[1]), _mul(d0, MC[2]), _add(a0, _mul(d0, MC[3])))
    return T11, T12, T22


@_jit
def _block2(T11, T12, T22, m, count, logdet, ld, neg):
    """End blocks (K11, K12, K21, K22) of a 4x4-state block over ``2^m``
    pieces, from the blocks ``T11, T12, T22`` of one piece's field matrix;
    per lane ``log D`` into ``ld`` (if ``logdet``) and the clamped count
    into ``neg`` (if ``count``), both (8,) and set here."""
    iT, det = _inv(T12)
    K11 = _sym(_mm(iT, T11))
    K22 = _sym(_mm(T22, iT))
    K12 = _mneg(iT)
    K21 = _tr(K12)
    for lane in range(WIDTH):
        ld[lane] = _log(_lane(det, lane)) * 2.0 ** m if logdet else 0j
        neg[lane] = 0
    for j in range(m):
        pv = _madd(K22, K11)
        ip, det = _inv(pv)
        mult = 2 ** (m - 1 - j)
        for lane in range(WIDTH):
            if count:
                neg[lane] += _neg2(vlane(pv[0][0], lane), vlane(pv[1][0], lane),
                                   vlane(pv[2][0], lane), vlane(pv[3][0], lane)) * mult
            if logdet:
                ld[lane] += _log(_lane(det, lane)) * float(mult)
        XA = _mm(ip, K21)
        XB = _mm(ip, K12)
        K12n = _mneg(_mm(K12, XB))
        K11 = _sym(_msub(K11, _mm(K12, XA)))
        K22 = _sym(_msub(K22, _mm(K21, XB)))
        K12 = K12n
        K21 = _tr(K12n)
    return K11, K12, K21, K22


@_jit
def _put(out, f0, nl, i, o, z):
    for lane in range(nl):
        out[f0 + lane, i, o] = _lane(z, lane)


@_jit
def _put2(out, f0, nl, i, o, K11, K12, K21, K22):
    for r in range(2):
        for c in range(2):
            _put(out, f0, nl, i, o + r * 4 + c, K11[2 * r + c])
            _put(out, f0, nl, i, o + r * 4 + 2 + c, K12[2 * r + c])
            _put(out, f0, nl, i, o + (2 + r) * 4 + c, K21[2 * r + c])
            _put(out, f0, nl, i, o + (2 + r) * 4 + 2 + c, K22[2 * r + c])


@_jit
def _lanes(a, f0):
    """Entries ``f0 ... f0 + 7`` of a complex 1-D array as lanes (past the
    end: the last entry; a single entry: in every lane)."""
    re = vzero()
    im = vzero()
    last = a.shape[0] - 1
    for lane in range(WIDTH):
        z = a[min(f0 + lane, last)]
        re = vset(re, lane, z.real)
        im = vset(im, lane, z.imag)
    return re, im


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
    n = omega.shape[0]
    lb = np.zeros(WIDTH, dtype=np.complex128)
    la = np.zeros(WIDTH, dtype=np.complex128)
    nb_ = np.zeros(WIDTH, dtype=np.int64)
    na = np.zeros(WIDTH, dtype=np.int64)
    lt = np.zeros(WIDTH, dtype=np.complex128)
    nt = np.zeros(WIDTH, dtype=np.int64)
    for f0 in range(0, n, WIDTH):
        nl = min(WIDTH, n - f0)
        g = f0 if props.shape[0] > 1 else 0
        Af, EI, kGA, GJ = (_lanes(props[:, 0], g), _lanes(props[:, 1], g),
                           _lanes(props[:, 2], g), _lanes(props[:, 3], g))
        mm, rr, rhoJ, EA = (_lanes(props[:, 4], g), _lanes(props[:, 5], g),
                            _lanes(props[:, 6], g), _lanes(props[:, 7], g))
        al, iK, m_ax, rho_f = (_lanes(props[:, 8], g), _lanes(props[:, 9], g),
                               _lanes(props[:, 10], g), _lanes(props[:, 11], g))
        w = _lanes(omega, f0)
        w2 = _mul(w, w)
        # bending (u, theta | F, M) in the first plane; the second plane's
        # system matrix is S A S, S = diag(1, -1, 1, -1) (the signs of the
        # rotation and the moment), so its end blocks are those of the first
        # with the off-diagonal signs flipped (exactly: a negation commutes
        # with rounding), and its log D and clamped count are the same
        c = _div(_real(1.0), kGA)
        e = _div(_real(1.0), EI)
        mu = _mul(w2, mm)
        rho = _mul(w2, rr)
        bs1, bs2 = _roots(_mul(_neg(w2), _add(_div(rr, EI), _div(mm, kGA))),
                          _mul(_neg(_div(_mul(w2, mm), EI)),
                               _sub(_real(1.0), _div(_mul(w2, rr), kGA))))
        # axial (uz, zeta | Fz, -P): A = [[0, C], [M, 0]]; the sign of P
        # flips row/column 3
        C00 = _div(_real(1.0), EA)
        C01 = _sub(_div(Af, EA), al)
        C10 = _sub(al, _div(Af, EA))
        C11 = _mul(Af, _sub(_sub(_mul(_real(2.0), al), iK), _div(Af, EA)))
        M00, M01, M10, M11 = m_ax, rho_f, _neg(rho_f), _div(_neg(_lanes(rho_v, f0)), Af)
        Cb = (C00, _neg(C01), C10, _neg(C11))
        nw2 = _neg(w2)
        Mb = (_mul(nw2, M00), _mul(nw2, M01), _mul(w2, M10), _mul(w2, M11))
        CM00 = _add(_mul(C00, M00), _mul(C01, M10))
        CM01 = _add(_mul(C00, M01), _mul(C01, M11))
        CM10 = _add(_mul(C10, M00), _mul(C11, M10))
        CM11 = _add(_mul(C10, M01), _mul(C11, M11))
        as1, as2 = _roots(_mul(nw2, _add(CM00, CM11)),
                          _mul(_mul(w2, w2), _sub(_mul(CM00, CM11), _mul(CM01, CM10))))
        # the square roots of every block's eigenvalues, once for all lengths
        br1, br2, ar1, ar2 = _sqrt(bs1), _sqrt(bs2), _sqrt(as1), _sqrt(as2)
        sr = _sqrt(_div(_mul(nw2, rhoJ), GJ))
        for i in range(lengths.shape[0]):
            m = ms[i]
            h = lengths[i] / 2.0 ** m
            a0, a1, d0, d1 = _coefficients(bs1, bs2, br1, br2, h)
            T11, T12, T22 = _bending_field(a0, a1, d0, d1, c, e, mu, rho)
            K11, K12, K21, K22 = _block2(T11, T12, T22, m, count, logdet, lb, nb_)
            _put2(K, f0, nl, i, 0, K11, K12, K21, K22)
            _put2(K, f0, nl, i, 16, _flip(K11), _flip(K12), _flip(K21), _flip(K22))
            a0, a1, d0, d1 = _coefficients(as1, as2, ar1, ar2, h)
            T11, T12, T22 = _axial_field(a0, a1, d0, d1, Cb, Mb)
            K11, K12, K21, K22 = _block2(T11, T12, T22, m, count, logdet, la, na)
            _put2(K, f0, nl, i, 32, K11, K12, K21, K22)
            # torsion (rz | Mz): T = c0(s) I + c1(s) A, A = [[0, 1/GJ], [-w2 rhoJ, 0]]
            hc = _real(h)
            a0, sc = _cosh_sinhc(_mul(sr, hc))
            a1 = _mul(hc, sc)
            T11, T12, T22 = a0, _div(a1, GJ), a0
            iT = _inf_if_zero(T12, _div(_real(1.0), T12))
            k11, k22, k12 = _mul(iT, T11), _mul(T22, iT), _neg(iT)
            k21 = k12
            for lane in range(WIDTH):
                lt[lane] = _log(_lane(T12, lane)) * 2.0 ** m if logdet else 0j
                nt[lane] = 0
            for j in range(m):
                pv = _add(k22, k11)
                ip = _inf_if_zero(pv, _div(_real(1.0), pv))
                for lane in range(WIDTH):
                    if count and vlane(pv[0], lane) < 0:
                        nt[lane] += 2 ** (m - 1 - j)
                    if logdet:
                        lt[lane] += _log(_lane(pv, lane)) * 2.0 ** (m - 1 - j)
                XA = _mul(ip, k21)
                XB = _mul(ip, k12)
                k12n = _mul(_neg(k12), XB)
                k11 = _sub(k11, _mul(k12, XA))
                k22 = _sub(k22, _mul(k21, XB))
                k12 = k12n
                k21 = k12n
            _put(K, f0, nl, i, 48, k11)
            _put(K, f0, nl, i, 49, k12)
            _put(K, f0, nl, i, 50, k21)
            _put(K, f0, nl, i, 51, k22)
            for lane in range(nl):
                ld[f0 + lane, i] = 2.0 * lb[lane] + la[lane] + lt[lane]
                J0[f0 + lane, i] = 2 * nb_[lane] + na[lane] + nt[lane]
