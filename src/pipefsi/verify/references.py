"""Independent reference values for ``pipefsi verify`` and the test suite.

Written from the field equations and closed forms of docs/theory.md and the
published sources of its references only; it shares no code with the solver: this module imports nothing from
pipefsi (tests/test_verify.py checks that), only numpy and mpmath.  The test
oracles ``tests/oracles/closed_forms.py`` re-export it, so the test suite and
the ``pipefsi verify`` catalogue use one copy.  SI units throughout (m, kg,
s, Pa, m^3/Pa); every frequency returned is in **Hz** (f = omega/2pi).

Contents: closed forms (wave speeds, liquid columns, beams, torsion, tip
mass, accumulator, branched networks, FDLL200, orifice between columns) and
two exact transfer-matrix calculations (the lateral Timoshenko block of
docs/theory.md#field-equations and the axial 4-equation block of sec. 3.3 for the Delft
benchmark), exponentiated with ``mpmath.expm`` at 30 digits.

Root finding policy
-------------------
Every transcendental equation is solved *completely* in the requested band:

* real problems are written in a "secular" form S(omega) that is strictly
  monotone between known poles (sums of tan / -cot / linear terms, or a
  dynamic stiffness), so each interval between consecutive poles holds exactly
  one root; poles shared by m terms hold an (m-1)-fold root that the secular
  form hides (modes with a node of the coupling variable, see
  :func:`branched_network_frequencies`);
* the complex problem (:func:`orifice_between_columns_frequencies`) is
  searched with the argument principle on a rectangle that is subdivided until
  every piece holds one root, whose count is re-checked at the end;
* the transfer-matrix determinants are bracketed on a fine double-precision
  scan (step far below the root spacing of the cases they serve) and polished
  with the bracketing Illinois method at 30 digits;
* every root is polished with ``mpmath.findroot`` at 30+ significant digits
  and returned as a Python/numpy float (complex for the orifice).

Time factor exp(+j omega t) (docs/theory.md#assumptions): a decaying mode has Im(omega) > 0.
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np

__all__ = [
    "skalak_wave_speeds",
    "korteweg_wave_speed",
    "axial_4eq_wave_speeds",
    "timoshenko_ss_frequencies",
    "euler_frequencies",
    "euler_beta_L",
    "cowper_kappa",
    "FDLL200",
    "fdll200_frequencies",
    "fdll200_families",
    "clamped_open_free_closed_frequencies",
    "liquid_column_frequencies",
    "accumulator_on_column_frequencies",
    "branched_network_frequencies",
    "torsion_fixed_fixed_frequencies",
    "cantilever_tip_mass_frequencies",
    "orifice_between_columns_frequencies",
    "beam_properties",
    "expm_batch",
    "lateral_characteristic",
    "first_order_drop",
    "scan_roots",
    "DELFT_A",
    "delft_coefficients",
    "axial_transfer_matrix",
    "delft_end_rows",
    "delft_characteristic",
    "delft_problem_a_frequencies",
    "delft_problem_a_response",
]

_DPS = 40          # working precision (decimal digits); results good to >= 30
_TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------------------
# small mpmath helpers
# ---------------------------------------------------------------------------

def _mpf(x):
    return mp.mpf(repr(float(x))) if not isinstance(x, mp.mpf) else x


def _solve_bracket(f, a, b):
    """Root of the real function ``f`` in [a, b] (mp numbers), f(a) f(b) < 0.

    Illinois (bracketing) iteration at the current mp precision, bisection as
    fallback, then a secant polish with ``mp.findroot`` that is only accepted
    if it stays inside the bracket and does not increase |f|.
    """
    fa, fb = f(a), f(b)
    if fa == 0:
        return a
    if fb == 0:
        return b
    if mp.sign(fa) == mp.sign(fb):
        raise ValueError("no sign change in bracket")
    x = None
    try:
        x = mp.findroot(f, (a, b), solver="illinois", verify=False, maxsteps=400)
        if not (a <= x <= b):
            x = None
    except Exception:  # pragma: no cover - fallback path
        x = None
    if x is None:  # bisection, ~ 2^-200 of the bracket
        lo, hi, flo = a, b, fa
        for _ in range(200):
            mid = (lo + hi) / 2
            fm = f(mid)
            if fm == 0:
                lo = hi = mid
                break
            if mp.sign(fm) == mp.sign(flo):
                lo, flo = mid, fm
            else:
                hi = mid
        x = (lo + hi) / 2
    try:  # polish
        x2 = mp.findroot(f, x, verify=False)
        if a <= x2 <= b and abs(f(x2)) <= abs(f(x)):
            x = x2
    except Exception:  # pragma: no cover
        pass
    return x


def _as_output(roots_mult, scale, return_multiplicity):
    """roots_mult: list of (mp omega-like, multiplicity); scale: omega -> Hz."""
    roots_mult = sorted(roots_mult, key=lambda t: t[0])
    if return_multiplicity:
        f = np.array([float(r * scale) for r, _ in roots_mult], dtype=float)
        m = np.array([int(k) for _, k in roots_mult], dtype=int)
        return f, m
    out = []
    for r, k in roots_mult:
        out.extend([float(r * scale)] * int(k))
    return np.array(out, dtype=float)


# ---------------------------------------------------------------------------
# 1.-2. axial wave speeds
# ---------------------------------------------------------------------------

def skalak_wave_speeds(Ri, e, E, nu, rho_t, K, rho_f):
    """Skalak/Tijsseling thin-wall coupled axial wave speeds.

    Source: docs/theory.md#closed-form-limits (Skalak 1956; Tijsseling 1996 review, J. Fluids
    Struct. 10:109-146, eq. for the 4-equation model, thin wall At = 2 pi R e):

        cF,S^2 = gamma^2 -/+ sqrt(gamma^4 - cf^2 ct^2)
        2 gamma^2 = cf^2 + ct^2 + 2 nu^2 (rho_f/rho_t)(R/e) cf^2
        cf^2 = K*/rho_f,  1/K* = 1/K + 2 R (1 - nu^2)/(E e),  ct^2 = E/rho_t

    Symbols: Ri = R pipe (inner) radius [m], e wall thickness [m], E Young's
    modulus [Pa], nu Poisson ratio [-], rho_t wall density [kg/m^3], K liquid
    bulk modulus [Pa], rho_f liquid density [kg/m^3].

    Returns (c_fluid_like, c_structure_like) in m/s: the '-' root (always the
    smaller) and the '+' root.  For a steel or plastic pipe with cf < ct these
    are the liquid-dominated and the wall-dominated waves; if cf > ct (very
    soft wall) the labels swap physically, the ordering (small, large) stays.
    """
    R = _mpf(Ri); e = _mpf(e); E = _mpf(E); nu = _mpf(nu)
    rt = _mpf(rho_t); K = _mpf(K); rf = _mpf(rho_f)
    with mp.workdps(_DPS):
        Ks = 1 / (1 / K + 2 * R * (1 - nu ** 2) / (E * e))
        cf2 = Ks / rf
        ct2 = E / rt
        g2 = (cf2 + ct2 + 2 * nu ** 2 * (rf / rt) * (R / e) * cf2) / 2
        d = mp.sqrt(g2 ** 2 - cf2 * ct2)
        lo = cf2 * ct2 / (g2 + d)  # = g2 - d, without cancellation
        hi = g2 + d
        return float(mp.sqrt(lo)), float(mp.sqrt(hi))


def korteweg_wave_speed(Ri, e, E, K, rho_f):
    """Classical Korteweg liquid wave speed, thin wall, no Poisson coupling:
    c = 1/sqrt(rho_f (1/K + 2R/(E e)))  [m/s].  Source: Delft Hydraulics Problem A, docs/theory.md#references
    (quoted 1025.7 m/s for Delft Problem A); Tijsseling 1996."""
    R = _mpf(Ri); e = _mpf(e); E = _mpf(E); K = _mpf(K); rf = _mpf(rho_f)
    with mp.workdps(_DPS):
        return float(1 / mp.sqrt(rf * (1 / K + 2 * R / (E * e))))


def axial_4eq_wave_speeds(Ri, Ro, E, nu, rho_t, K, rho_f, wall="thick", Ke=None):
    """Two axial wave speeds of the 4-equation model of docs/theory.md#field-equations.

    Coefficients (docs/theory.md#field-equations), Af = pi Ri^2:
      thick (Lame, default): At = pi (Ro^2 - Ri^2),  alpha = 2 nu Af/(E At),
          1/Ke = 1/K + (2/E)[(Ro^2 + Ri^2)/(Ro^2 - Ri^2) + nu]
      thin (Tijsseling): e = Ro - Ri, At = 2 pi Ri e, alpha = nu Ri/(E e),
          1/Ke = 1/K + 2 Ri/(E e)
    ``Ke`` [Pa] (optional) overrides the effective modulus (measured wave speed
    c: Ke = rho_f c^2), as docs/theory.md#field-equations allows.

    Derivation (independent of the solver).  With N = Fz + Af P the wall force
    and w the absolute liquid displacement, docs/theory.md#field-equations gives
        uz' = N/(E At) - alpha P,   w' = (alpha/Af) N - P/Ke,
        N'  = Fz' + Af P' = -omega^2 rho_t At uz,   P' = omega^2 rho_f w.
    Eliminating N and P:  [uz; w]'' = -omega^2 M [uz; w] with
        M = [[rho_t/E,               alpha rho_f],
             [alpha rho_t At/Af,     rho_f/Ke   ]].
    Waves exp(-j omega z/c) need 1/c^2 = eigenvalue of M; both eigenvalues are
    real and positive (M is similar to a symmetric positive definite matrix).
    For the thin option, trace M and det M equal Skalak's 1/cF^2 + 1/cS^2 and
    1/(cF cS)^2, so it reproduces :func:`skalak_wave_speeds` exactly.

    Returns (c_small, c_large) [m/s] = (fluid-like, structure-like) when the
    liquid wave is the slower one, as for metal pipes.
    """
    Ri = _mpf(Ri); Ro = _mpf(Ro); E = _mpf(E); nu = _mpf(nu)
    rt = _mpf(rho_t); K = _mpf(K); rf = _mpf(rho_f)
    with mp.workdps(_DPS):
        Af = mp.pi * Ri ** 2
        if wall == "thick":
            At = mp.pi * (Ro ** 2 - Ri ** 2)
            alpha = 2 * nu * Af / (E * At)
            inv_Ke = 1 / K + (2 / E) * ((Ro ** 2 + Ri ** 2) / (Ro ** 2 - Ri ** 2) + nu)
        elif wall == "thin":
            e = Ro - Ri
            At = 2 * mp.pi * Ri * e
            alpha = nu * Ri / (E * e)
            inv_Ke = 1 / K + 2 * Ri / (E * e)
        else:
            raise ValueError("wall must be 'thick' or 'thin'")
        if Ke is not None:
            inv_Ke = 1 / _mpf(Ke)
        m11 = rt / E
        m12 = alpha * rf
        m21 = alpha * rt * At / Af
        m22 = rf * inv_Ke
        tr = m11 + m22
        det = m11 * m22 - m12 * m21
        disc = mp.sqrt((m11 - m22) ** 2 + 4 * m12 * m21)
        lam_big = (tr + disc) / 2
        lam_small = det / lam_big  # the other root, cancellation-free
        return float(1 / mp.sqrt(lam_big)), float(1 / mp.sqrt(lam_small))


# ---------------------------------------------------------------------------
# 3.-4. beams
# ---------------------------------------------------------------------------

def timoshenko_ss_frequencies(L, n_max, E, G, kappa, It, At, m, r):
    """Lower (bending) branch of the simply supported Timoshenko beam, Hz.

    Source: docs/theory.md#closed-form-limits (and sec. 3.1 field equations): for mode n,
    k = n pi/L, omega^2 solves
        (kappa G At k^2 - omega^2 m)(E It k^2 + kappa G At - omega^2 r)
            = (kappa G At k)^2.
    With a = kappa G At, b = E It, x = omega^2 this is
        m r x^2 - [m (b k^2 + a) + r a k^2] x + a b k^4 = 0,
    whose smaller root is taken as x = 2C/(B + sqrt(B^2 - 4 A C))
    (cancellation-free; r = 0 gives x = a b k^4/(m (b k^2 + a))).

    Symbols: L span [m]; E [Pa]; G shear modulus [Pa]; kappa shear
    coefficient [-]; It wall second moment of area [m^4]; At wall area [m^2];
    m line mass (wall + liquid) [kg/m]; r rotary inertia per length
    rho_t It + rho_f If [kg m]. Returns array of n_max frequencies (each one
    is a double mode, x and y planes).
    """
    L = _mpf(L); E = _mpf(E); G = _mpf(G); kap = _mpf(kappa)
    It = _mpf(It); At = _mpf(At); m = _mpf(m); r = _mpf(r)
    out = []
    with mp.workdps(_DPS):
        a = kap * G * At
        b = E * It
        for n in range(1, int(n_max) + 1):
            k = n * mp.pi / L
            A = m * r
            B = m * (b * k ** 2 + a) + r * a * k ** 2
            C = a * b * k ** 4
            x = 2 * C / (B + mp.sqrt(B ** 2 - 4 * A * C))
            out.append(float(mp.sqrt(x) / (2 * mp.pi)))
    return np.array(out)


def euler_frequencies(beta_L, L, EI, m):
    """Euler-Bernoulli natural frequencies f = (beta L)^2/(2 pi L^2) sqrt(EI/m).

    Source: docs/theory.md#references (Thomson, Theory of Vibration, App. D).
    beta_L scalar or array [-]; L [m]; EI [N m^2]; m line mass [kg/m]. Hz.
    """
    bl = np.asarray(beta_L, dtype=float)
    return bl ** 2 / (_TWO_PI * L ** 2) * math.sqrt(EI / m)


def euler_beta_L(ends, n_max):
    """First n_max eigenvalues beta_n L of a uniform Euler-Bernoulli beam.

    ends: 'pinned-pinned' (n pi), 'clamped-clamped' or 'free-free' (elastic
    modes; cos x cosh x = 1), 'clamped-free' (cos x cosh x = -1),
    'clamped-pinned' (tan x = tanh x).  Source: docs/theory.md#references (Thomson
    App. D) and Blevins, Formulas for Natural Frequency and Mode Shape, Tab. 8-1.
    Brackets: cos x -/+ sech x changes sign exactly once in each
    [n pi, (n+1) pi] (n >= 1; for clamped-free also [0, pi]);
    sin x - cos x tanh x once in each (n pi, n pi + pi/2), n >= 1
    (tan x - tanh x is increasing on every branch of tan).
    """
    n_max = int(n_max)
    out = []
    with mp.workdps(_DPS):
        if ends == "pinned-pinned":
            out = [mp.pi * n for n in range(1, n_max + 1)]
        elif ends in ("clamped-clamped", "free-free"):
            f = lambda x: mp.cos(x) - mp.sech(x)
            out = [_solve_bracket(f, n * mp.pi, (n + 1) * mp.pi) for n in range(1, n_max + 1)]
        elif ends == "clamped-free":
            f = lambda x: mp.cos(x) + mp.sech(x)
            out = [_solve_bracket(f, n * mp.pi, (n + 1) * mp.pi) for n in range(0, n_max)]
        elif ends == "clamped-pinned":
            f = lambda x: mp.sin(x) - mp.cos(x) * mp.tanh(x)
            out = [_solve_bracket(f, n * mp.pi, n * mp.pi + mp.pi / 2) for n in range(1, n_max + 1)]
        else:
            raise ValueError(ends)
        return np.array([float(x) for x in out])


def cowper_kappa(Ri, Ro, nu):
    """Cowper's shear coefficient of a hollow circular section.

    Source: docs/theory.md#field-equations (Cowper 1966, J. Appl. Mech. 33:335):
        kappa = 6 (1+nu)(1+m^2)^2 / ((7+6 nu)(1+m^2)^2 + (20+12 nu) m^2),
        m = Ri/Ro.
    Limits: solid (m=0) 6(1+nu)/(7+6nu); thin tube (m->1) 2(1+nu)/(4+3nu).
    """
    mr = Ri / Ro
    q = (1.0 + mr * mr) ** 2
    return 6.0 * (1.0 + nu) * q / ((7.0 + 6.0 * nu) * q + (20.0 + 12.0 * nu) * mr * mr)


# ---------------------------------------------------------------------------
# generic monotone secular-function root finder
# ---------------------------------------------------------------------------

def _secular_roots(terms, w_max, pole_rtol=1e-12):
    """All roots in (0, w_max] of S(omega) = sum_i weight_i g_i(omega tau_i).

    terms: list of (kind, weight, tau) with weight > 0 and, for 'tan'/'mcot',
    tau > 0 [s]:
        'tan'  : g = tan(omega tau)      poles omega = (n + 1/2) pi/tau, n >= 0
        'mcot' : g = -cot(omega tau)     poles omega = n pi/tau, n >= 1
        'lin'  : g = omega (tau ignored) no pole
    Every term is strictly increasing in omega, hence so is S between
    consecutive poles, and S runs from -inf (right of a pole) to +inf (left of
    the next): exactly one root per open interval between distinct poles, and
    in the first (from 0+) and last (to w_max) partial intervals at most one,
    decided by the end signs.  A pole shared by m terms is an (m-1)-fold root
    of the entire characteristic function S * prod(denominators): the residues
    all have the same sign, so the order of that zero is exactly m-1.
    Poles closer than pole_rtol (relative) are merged.
    Returns list of (omega mpf, multiplicity).
    """
    with mp.workdps(_DPS):
        w_max = _mpf(w_max)
        terms = [(k, _mpf(w), _mpf(t)) for k, w, t in terms]
        for kind, wt, tau in terms:
            if wt <= 0 or (kind != "lin" and tau <= 0):
                raise ValueError("secular terms need weight > 0 and tau > 0")

        def S(w):
            s = mp.mpf(0)
            for kind, wt, tau in terms:
                if kind == "tan":
                    s += wt * mp.tan(w * tau)
                elif kind == "mcot":
                    s -= wt * mp.cot(w * tau)
                elif kind == "lin":
                    s += wt * w
                else:
                    raise ValueError(kind)
            return s

        poles = []
        for kind, wt, tau in terms:
            if kind == "lin":
                continue
            n = 0 if kind == "tan" else 1
            while True:
                p = (n + mp.mpf(1) / 2) * mp.pi / tau if kind == "tan" else n * mp.pi / tau
                if p > w_max:
                    break
                poles.append(p)
                n += 1
        poles.sort()
        groups = []  # [first pole, last pole, count]
        for p in poles:
            if groups and abs(p - groups[-1][1]) <= pole_rtol * p:
                groups[-1][1] = p
                groups[-1][2] += 1
            else:
                groups.append([p, p, 1])

        roots = []
        for p0, p1, cnt in groups:
            if cnt >= 2:
                # exact coincidence: p0 == p1; near-coincidence (within
                # pole_rtol): the m-1 roots lie in [p0, p1]
                roots.append(((p0 + p1) / 2, cnt - 1))

        # intervals between distinct pole groups: (left, right, right_is_pole)
        bounds = [(mp.mpf(0), mp.mpf(0))] + [(g[0], g[1]) for g in groups]
        for i in range(len(bounds)):
            a = bounds[i][1]
            if i + 1 < len(bounds):
                b, right_is_pole = bounds[i + 1][0], True
            else:
                b, right_is_pole = w_max, False
            if b <= a:
                continue
            eps = (b - a) * mp.mpf(10) ** (-22)
            aa = a + eps
            bb = b - eps if right_is_pole else b
            sa, sb = S(aa), S(bb)
            if sa < 0 < sb:
                roots.append((_solve_bracket(S, aa, bb), 1))
            elif sb == 0 and not right_is_pole:
                roots.append((bb, 1))
            elif right_is_pole and i > 0:
                raise RuntimeError("secular function not monotone: bad input?")
        roots.sort(key=lambda t: t[0])
        return roots


# ---------------------------------------------------------------------------
# 5. FDLL200 and the general clamped/open - free/closed axial problem
# ---------------------------------------------------------------------------

FDLL200 = dict(
    L=1.0, Ro=0.100, Ri=0.090, E=1.0e10, rho_t=1.0e4, rho_f=1000.0, c_f=1000.0,
)
"""Data of code_aster FDLL200 (docs/theory.md#references); c_f already includes
the wall compliance, Poisson coupling absent."""


def clamped_open_free_closed_frequencies(L, At, Af, E, rho_t, rho_f, c_f, f_max,
                                         return_multiplicity=False):
    """Axial FSI of a straight pipe: z=0 wall clamped & liquid at a reservoir
    (P=0); z=L wall free, closed by a massless cap.  No Poisson coupling.

    Source: derived here (junction coupling as in docs/theory.md#couplings:
    closed end zeta = 0, free end total force F = N - P Af = 0); reduces to
    docs/theory.md#references (FDLL200) for equal wave speeds.

    Derivation.  Wall: uz'' + (omega/c_t)^2 uz = 0, N = E At uz',
    c_t = sqrt(E/rho_t).  Liquid: P' = omega^2 rho_f w, w' = -P/Ke,
    Ke = rho_f c_f^2, so w'' + (omega/c_f)^2 w = 0.  z=0: uz = 0, P = 0
    (w' = 0):  uz = A sin(kt z),  w = B cos(kf z).
    z=L, cap moving with the wall (zeta = 0):  w(L) = uz(L) = X;
    free, massless cap: N(L) = P(L) Af (the liquid pushes the cap outwards
    and puts the wall in tension).  Hence
        N(L) = E At kt cot(kt L) X,    P(L) Af = Ke Af kf tan(kf L) X,
    and the frequency equation (divided by omega), a = omega L/c_t,
    b = omega L/c_f, Zt = rho_t c_t At, Zf = rho_f c_f Af:
        D(omega) = Zt cos a cos b - Zf sin a sin b = 0
        <=>  S(omega) = Zf tan b - Zt cot a = 0   (where sin a cos b != 0).
    S is strictly increasing between its poles (a = n pi: wall clamped-clamped
    modes; b = (n+1/2) pi: liquid open-closed modes).  A pole of both terms at
    once is a root of D with X = 0 (cap at rest; wall and liquid each in
    their own mode, amplitudes tied by N(L) = P(L) Af).
    Equal speeds c: tan^2(omega L/c) = Zt/Zf = (At/Af) E/(rho_f c^2), i.e.
    |tan| = r, the families kL = atan r + n pi and pi - atan r + n pi.

    Symbols: L [m], At wall area [m^2], Af flow area [m^2], E [Pa], rho_t,
    rho_f [kg/m^3], c_f liquid wave speed incl. wall compliance [m/s],
    f_max [Hz].  Returns Hz (repeated by multiplicity, or (f, mult)).
    """
    with mp.workdps(_DPS):
        L = _mpf(L); At = _mpf(At); Af = _mpf(Af); E = _mpf(E)
        rt = _mpf(rho_t); rf = _mpf(rho_f); cf = _mpf(c_f)
        ct = mp.sqrt(E / rt)
        Zt = rt * ct * At
        Zf = rf * cf * Af
        terms = [("tan", Zf, L / cf), ("mcot", Zt, L / ct)]
        roots = _secular_roots(terms, 2 * mp.pi * _mpf(f_max))
        return _as_output(roots, 1 / (2 * mp.pi), return_multiplicity)


def fdll200_frequencies(f_max, data=None):
    """Natural frequencies of code_aster FDLL200 up to f_max [Hz].

    Source: code_aster FDLL200, docs/theory.md#references.  Equal wall and liquid speeds c = 1000 m/s;
    the correct characteristic equation (derived in
    :func:`clamped_open_free_closed_frequencies`) is
        tan^2(omega L/c) = (At/Af) E/(rho_f c^2) = r^2,
    i.e. omega L/c = atan r + n pi  or  pi - atan r + n pi  (n >= 0).
    First root 157.93981 Hz.  Computed with the general solver; the two
    families are used as a cross-check in the tests.
    """
    d = dict(FDLL200 if data is None else data)
    At = math.pi * (d["Ro"] ** 2 - d["Ri"] ** 2)
    Af = math.pi * d["Ri"] ** 2
    return clamped_open_free_closed_frequencies(
        d["L"], At, Af, d["E"], d["rho_t"], d["rho_f"], d["c_f"], f_max)


def fdll200_families(f_max, data=None):
    """Closed-form families of FDLL200 (equal speeds): kL = atan r + n pi and
    kL = pi - atan r + n pi, r = sqrt((At/Af) E/(rho_f c^2)); Hz, sorted."""
    d = dict(FDLL200 if data is None else data)
    with mp.workdps(_DPS):
        Ro, Ri = _mpf(d["Ro"]), _mpf(d["Ri"])
        At = mp.pi * (Ro ** 2 - Ri ** 2)
        Af = mp.pi * Ri ** 2
        c = _mpf(d["c_f"]); L = _mpf(d["L"])
        r = mp.sqrt(At / Af * _mpf(d["E"]) / (_mpf(d["rho_f"]) * c ** 2))
        out = []
        n = 0
        while True:
            added = False
            for x in (mp.atan(r) + n * mp.pi, mp.pi - mp.atan(r) + n * mp.pi):
                f = x * c / (2 * mp.pi * L)
                if f <= f_max:
                    out.append(float(f))
                    added = True
            if not added:
                break
            n += 1
        return np.array(sorted(out))


# ---------------------------------------------------------------------------
# 6. liquid column
# ---------------------------------------------------------------------------

def liquid_column_frequencies(L, c, ends=("closed", "closed"), f_max=None, n_max=None):
    """Liquid column in a rigid (or nu = 0) pipe.

    Source: docs/theory.md#closed-form-limits.  closed-closed and open-open: f_n = n c/(2L);
    open-closed (either order): f_n = (2n-1) c/(4L); n >= 1.  L [m], c [m/s]
    (c = sqrt(Ke/rho_f)).  Returns all f <= f_max (Hz), or the first n_max.
    """
    kinds = tuple(ends)
    if any(k not in ("open", "closed") for k in kinds) or len(kinds) != 2:
        raise ValueError(ends)
    mixed = kinds[0] != kinds[1]
    f_of_n = (lambda n: (2 * n - 1) * c / (4.0 * L)) if mixed else (lambda n: n * c / (2.0 * L))
    out = []
    n = 1
    while True:
        f = f_of_n(n)
        if (f_max is not None and f > f_max) or (n_max is not None and n > n_max):
            break
        if f_max is None and n_max is None:
            raise ValueError("give f_max or n_max")
        out.append(f)
        n += 1
    return np.array(out)


# ---------------------------------------------------------------------------
# 7. accumulator (Helmholtz) on a column
# ---------------------------------------------------------------------------

def accumulator_on_column_frequencies(L, c, rho_f, Af, C, f_max):
    """Rigid line, reservoir (P = 0) at z = 0, accumulator of compliance C at
    the otherwise closed end z = L.

    Source: docs/theory.md#closed-form-limits:  cos(kL) - (omega C rho_f c/Af) sin(kL) = 0,
    k = omega/c.  Re-derived: P = P0 sin(kz); volume flow Q = j Af P'/(omega
    rho_f) = j (Af/(rho_f c)) P0 cos(kz); the accumulator takes
    Q(L) = j omega C P(L)  =>  (Af/(rho_f c)) cos kL = omega C sin kL.
    Secular form S = omega C rho_f c/Af - cot(kL), strictly increasing between
    the poles kL = n pi: exactly one root in every (n pi, (n+1) pi), n >= 0.
    C -> 0: quarter-wave (2n-1) c/(4L); C -> inf: half-wave n c/(2L) plus the
    Helmholtz mode omega^2 = Af/(rho_f L C).

    L [m], c [m/s], rho_f [kg/m^3], Af [m^2], C [m^3/Pa], f_max [Hz] -> Hz.
    """
    with mp.workdps(_DPS):
        c_ = _mpf(c)
        terms = [("mcot", mp.mpf(1), _mpf(L) / c_)]
        if C > 0:
            terms.append(("lin", _mpf(C) * _mpf(rho_f) * c_ / _mpf(Af), 0))
        elif C < 0:
            raise ValueError("C >= 0")
        roots = _secular_roots(terms, 2 * mp.pi * _mpf(f_max))
        return _as_output(roots, 1 / (2 * mp.pi), False)


# ---------------------------------------------------------------------------
# 8. branched rigid-pipe network with one junction
# ---------------------------------------------------------------------------

def branched_network_frequencies(branches, rho_f, c, f_max, return_multiplicity=False):
    """Natural frequencies of a rigid-pipe liquid network with ONE junction.

    branches: iterable of dict(length=l [m], area=Af [m^2], end='closed'|'open',
    optional c=branch wave speed [m/s]).  rho_f [kg/m^3], c [m/s], f_max [Hz].

    Source: docs/theory.md#closed-form-limits.  Branch admittance seen from the junction
    (Q into the branch / P_junction): closed end  j (Af/(rho_f c)) tan(k l),
    open end  -j (Af/(rho_f c)) cot(k l).  (Derivation: closed at z = l,
    P = P_J cos k(z - l)/cos kl, Q = j Af P'/(omega rho_f); open: P = P_J
    sin k(l - z)/sin kl.)  Continuity of volume at the junction:
        sum_i Y_i(omega) = 0    if P_J != 0.                          (1)
    Modes with P_J = 0 are missed by (1): they occur where m >= 2 branches
    have a pole at the same omega (closed: k l = (n + 1/2) pi, open:
    k l = n pi: the branch's own mode with a pressure node at the junction).
    The complete characteristic function is the entire function
        D(omega) = sum_i N_i prod_{j != i} D_j,   Y_i = (j Af_i/rho_f c_i) N_i/D_i,
    (N, D) = (sin kl, cos kl) closed, (-cos kl, sin kl) open.  At a pole shared
    by m branches D has a zero of order exactly m - 1 (residues of all branch
    admittances have the same sign), i.e. m - 1 independent modes with
    P_J = 0 (the m branch-modes subject to the single constraint sum Q_i = 0).
    Between distinct poles sum Y_i/j is strictly increasing: one root each.
    omega = 0 (all closed: S(0) = 0) is not a mode and is never reported; with
    an open branch there is no zero mode either.  rho_f cancels.

    Returns Hz with repeats for multiple roots, or (f, multiplicity).
    """
    with mp.workdps(_DPS):
        terms = []
        for b in branches:
            cb = _mpf(b.get("c", c))
            w = _mpf(b["area"]) / (_mpf(rho_f) * cb)
            tau = _mpf(b["length"]) / cb
            end = b.get("end", "closed")
            if end == "closed":
                terms.append(("tan", w, tau))
            elif end == "open":
                terms.append(("mcot", w, tau))
            else:
                raise ValueError(end)
        roots = _secular_roots(terms, 2 * mp.pi * _mpf(f_max))
        return _as_output(roots, 1 / (2 * mp.pi), return_multiplicity)


# ---------------------------------------------------------------------------
# 9. torsion
# ---------------------------------------------------------------------------

def torsion_fixed_fixed_frequencies(L, G, rho_t, n_max):
    """Torsion, both ends fixed: f_n = (n/(2L)) sqrt(G/rho_t), n = 1..n_max.

    Source: docs/theory.md#closed-form-limits (from sec. 3.2: theta'' + omega^2 (rho_t/G)
    theta = 0; the liquid does not take part).  L [m], G [Pa], rho_t [kg/m^3].
    """
    n = np.arange(1, int(n_max) + 1)
    return n / (2.0 * L) * math.sqrt(G / rho_t)


# ---------------------------------------------------------------------------
# 10. cantilever with tip mass
# ---------------------------------------------------------------------------

def cantilever_tip_mass_frequencies(L, EI, m, M_tip, f_max):
    """Euler-Bernoulli cantilever (clamped at 0) with a point mass M_tip at the
    free end, rotary inertia of the mass neglected.

    Source: docs/theory.md#closed-form-limits ("mass on the end of a pipe"); Blevins, Formulas
    for Natural Frequency and Mode Shape, Tab. 8-8.  Derived here: W = A(cos -
    cosh) + B(sin - sinh)(beta z); W''(L) = 0 and E I W'''(L) = -omega^2 M W(L)
    (Hamilton), omega^2 = beta^4 EI/m, give with x = beta L, mu = M/(m L):
        1 + cos x cosh x + mu x (cos x sinh x - sin x cosh x) = 0,
    solved as  sech x + cos x + mu x (cos x tanh x - sin x) = 0.
    Completeness: the tip dynamic stiffness of the beam, K_b(omega), decreases
    between its poles, which are the clamped-pinned frequencies (zeros of
    sin x cosh x - cos x sinh x); K_b - omega^2 M = 0 has exactly one root in
    (0, x1) and in every (x_n, x_{n+1}); the function is nonzero at x_n.

    L [m], EI [N m^2], m line mass [kg/m], M_tip [kg], f_max [Hz] -> Hz.
    """
    if M_tip < 0:
        raise ValueError("M_tip >= 0")
    with mp.workdps(_DPS):
        L = _mpf(L); EI = _mpf(EI); m = _mpf(m); mu = _mpf(M_tip) / (m * L)
        wmax = 2 * mp.pi * _mpf(f_max)
        xmax = mp.sqrt(mp.sqrt(wmax ** 2 * m / EI)) * L

        def F(x):
            return mp.sech(x) + mp.cos(x) + mu * x * (mp.cos(x) * mp.tanh(x) - mp.sin(x))

        cp = lambda x: mp.sin(x) - mp.cos(x) * mp.tanh(x)
        edges = [mp.mpf(10) ** (-30)]
        n = 1
        while True:
            xn = _solve_bracket(cp, n * mp.pi, n * mp.pi + mp.pi / 2)
            if xn >= xmax:
                break
            edges.append(xn)
            n += 1
        edges.append(xmax)
        roots = []
        for i in range(len(edges) - 1):
            a, b = edges[i], edges[i + 1]
            fa, fb = F(a), F(b)
            last = i == len(edges) - 2
            if mp.sign(fa) != mp.sign(fb):
                roots.append(_solve_bracket(F, a, b))
            elif not last:
                raise RuntimeError("tip-mass bracket without sign change")
        scale = mp.sqrt(EI / m) / (2 * mp.pi * L ** 2)
        return np.array([float(x ** 2 * scale) for x in roots])


# ---------------------------------------------------------------------------
# 11. orifice between two columns (complex roots)
# ---------------------------------------------------------------------------

def _orifice_char(L1, L2, Z0, c, R, Lo, ends, lib, j):
    """Characteristic function F(omega) of :func:`orifice_between_columns_frequencies`
    built with the math backend ``lib`` (numpy or mpmath)."""
    def parts(Lc, end, k):
        # column impedance P/Q seen from the orifice = n/d (before the sign
        # convention of the side, see the docstring of the public function)
        if end == "closed":
            return j * Z0 * lib.cos(k * Lc), lib.sin(k * Lc)
        return -j * Z0 * lib.sin(k * Lc), lib.cos(k * Lc)

    def F(w):
        k = w / c
        n1, d1 = parts(L1, ends[0], k)
        n2, d2 = parts(L2, ends[1], k)
        return n1 * d2 + n2 * d1 - (R + j * w * Lo) * d1 * d2

    return F


def orifice_between_columns_frequencies(L1, L2, Af, c, rho_f, R, f_max, L_o=0.0,
                                        ends=("closed", "closed"), f_imag_max=None):
    """Complex natural frequencies of two rigid liquid columns in series joined
    by an orifice of lumped impedance Zo = R + j omega L_o (Delta P = Zo Q).

    Source: derived here from 1-D impedances (docs/theory.md#point-components orifice:
    P_out = P_in - Zo j omega zeta, Q = j omega zeta).  Column 1 occupies
    0 < z < L1 with its far end at z = 0; column 2 continues from the orifice
    to its far end at distance L2; both have flow area Af and speed c; Q > 0
    flows from column 1 to column 2; Z0 = rho_f c/Af.  With
    Q = j Af P'/(omega rho_f), the pressures at the orifice faces are
        P1 = z1 Q,   P2 = -z2 Q,
        z_i = j Z0 cot(k L_i)  (far end closed),  -j Z0 tan(k L_i)  (open),
    and the orifice law P1 - P2 = Zo Q gives, multiplied by the denominators
    (z_i = n_i/d_i; closed (jZ0 cos, sin), open (-jZ0 sin, cos)):
        F(omega) = n1 d2 + n2 d1 - (R + j omega L_o) d1 d2 = 0.
    F is entire and also holds the modes with Q = 0 (both columns in their own
    mode with equal orifice pressures).  Closed-closed: F = j Z0 sin(k(L1+L2))
    - Zo sin kL1 sin kL2, which for Zo = 0 is the closed-closed column of
    length L1 + L2.  omega = 0 is a spurious simple zero for closed-closed
    (and for open-open with R = 0, where it is the rigid slug) and is divided
    out; it is never reported.

    Search: argument principle on the rectangle
    -eps <= Re omega <= 2 pi f_max, -eta <= Im omega <= 2 pi f_imag_max
    (default f_imag_max = f_max), recursive subdivision until one root per
    piece, centroid estimate (1/2 pi j) oint omega F'/F, polish with
    mpmath.findroot at 40 digits, total count re-checked.  Roots with
    Re omega < 0 (mirror images -conj(omega) of the reported ones) are dropped;
    purely imaginary (overdamped) roots are kept with Re = 0.

    Symbols: L1, L2 [m]; Af [m^2]; c [m/s]; rho_f [kg/m^3]; R [Pa s/m^3];
    L_o [kg/m^4] (e.g. rho_f l_o/A_o); f_max, f_imag_max [Hz].
    Returns complex ndarray f = omega/(2 pi) [Hz], sorted by real part;
    Im f > 0 for decaying modes (time factor exp(+j omega t)).
    """
    ends = tuple(ends)
    if any(e not in ("open", "closed") for e in ends):
        raise ValueError(ends)
    if R < 0 or L_o < 0:
        raise ValueError("passive orifice needs R >= 0 and L_o >= 0")
    f_imag_max = f_max if f_imag_max is None else f_imag_max
    Z0 = rho_f * c / Af
    divide = ends == ("closed", "closed") or (ends == ("open", "open") and R == 0)

    Fn = _orifice_char(L1, L2, Z0, c, R, L_o, ends, np, 1j)
    Gn = (lambda w: Fn(w) / w) if divide else Fn
    with mp.workdps(_DPS):
        Fm = _orifice_char(_mpf(L1), _mpf(L2), _mpf(Z0), _mpf(c), _mpf(R), _mpf(L_o),
                           ends, mp, mp.mpc(0, 1))
        Gm = (lambda w: Fm(w) / w) if divide else Fm

    T = (L1 + L2) / c                        # time scale [s]
    spacing = math.pi / T                    # lossless mode spacing [rad/s]
    x0, x1 = -0.01 * spacing, _TWO_PI * f_max
    y0, y1 = -0.01 * spacing, _TWO_PI * f_imag_max
    roots = _complex_roots_rect(Gn, Gm, x0, x1, y0, y1, T)
    out = []
    for z in roots:
        if abs(z.imag) <= 1e-20 * abs(z):   # real root (undamped mode)
            z = complex(z.real, 0.0)
        if abs(z.real) <= 1e-12 * abs(z):   # purely imaginary (overdamped)
            out.append(complex(0.0, z.imag) / _TWO_PI)
        elif z.real > 0:
            out.append(z / _TWO_PI)
    out.sort(key=lambda f: (f.real, f.imag))
    return np.array(out, dtype=complex)


# ---- argument-principle machinery -----------------------------------------

class _OnContour(Exception):
    pass


def _edge(G, za, zb, T, thr=0.25, max_pts=2 ** 18):
    """Change of log G along the segment za -> zb (adaptive in arg G).

    Returns (d_arg, moment) with d_arg = Delta arg G and
    moment = integral of z d(log G) (trapezoid in log G)."""
    n0 = 32 + int(24 * abs(zb - za) * T / math.pi)
    t = np.linspace(0.0, 1.0, n0 + 1)
    for _ in range(60):
        z = za + (zb - za) * t
        g = G(z)
        if not np.all(np.isfinite(g)):
            raise OverflowError("characteristic function overflow; lower f_imag_max")
        if np.any(g == 0):
            raise _OnContour
        dphi = np.angle(g[1:] / g[:-1])
        bad = np.abs(dphi) > thr
        if not bad.any():
            dlog = np.log(np.abs(g[1:] / g[:-1])) + 1j * dphi
            zm = 0.5 * (z[1:] + z[:-1])
            return float(dphi.sum()), complex(np.sum(zm * dlog))
        if t.size > max_pts or np.min(np.diff(t)[bad]) < 1e-13:
            raise _OnContour
        mids = 0.5 * (t[:-1][bad] + t[1:][bad])
        t = np.sort(np.concatenate([t, mids]))
    raise _OnContour


def _count(G, x0, x1, y0, y1, T):
    corners = [complex(x0, y0), complex(x1, y0), complex(x1, y1), complex(x0, y1)]
    tot, mom = 0.0, 0j
    for a, b in zip(corners, corners[1:] + corners[:1]):
        d, m_ = _edge(G, a, b, T)
        tot += d
        mom += m_
    n = tot / (2 * math.pi)
    N = int(round(n))
    if abs(n - N) > 0.05:
        raise _OnContour
    return N, mom / (2j * math.pi)


def _count_safe(G, x0, x1, y0, y1, T, scale):
    """Count with the rectangle nudged outwards if a root sits on its edge."""
    for k in range(8):
        try:
            return _count(G, x0, x1, y0, y1, T) + ((x0, x1, y0, y1),)
        except _OnContour:
            d = scale * 1e-7 * (3.1 ** k)
            x0, x1, y0, y1 = x0 - 0.7 * d, x1 + d, y0 - 0.9 * d, y1 + 1.1 * d
    raise RuntimeError("could not place contour off the roots")


def _complex_roots_rect(Gn, Gm, x0, x1, y0, y1, T):
    scale = max(abs(x1 - x0), abs(y1 - y0))
    N_tot, _, rect = _count_safe(Gn, x0, x1, y0, y1, T, scale)
    found = []
    stack = [(rect, N_tot, 0)]
    while stack:
        (a0, a1, b0, b1), N, depth = stack.pop()
        if N == 0:
            continue
        if N == 1 or depth > 60:
            _, mom, r2 = _count_safe(Gn, a0, a1, b0, b1, T, scale)
            est = mom if N == 1 else mom / N
            z = _polish_complex(Gm, est)
            a0, a1, b0, b1 = r2
            pad = 1e-9 * scale
            inside = (a0 - pad <= z.real <= a1 + pad) and (b0 - pad <= z.imag <= b1 + pad)
            if inside or depth > 60:
                found.extend([z] * N)
                continue
        # split the longer side at a slightly off-centre line
        if (a1 - a0) >= (b1 - b0):
            s = a0 + 0.5123 * (a1 - a0)
            halves = [(a0, s, b0, b1), (s, a1, b0, b1)]
        else:
            s = b0 + 0.5123 * (b1 - b0)
            halves = [(a0, a1, b0, s), (a0, a1, s, b1)]
        counts = []
        for h in halves:
            n_h, _, hr = _count_safe(Gn, *h, T, scale)
            counts.append((hr, n_h))
        if sum(n for _, n in counts) != N:
            # nudged sub-rectangles overlap a root on the cut: retry other cut
            s = a0 + 0.4711 * (a1 - a0) if (a1 - a0) >= (b1 - b0) else b0 + 0.4711 * (b1 - b0)
            if (a1 - a0) >= (b1 - b0):
                halves = [(a0, s, b0, b1), (s, a1, b0, b1)]
            else:
                halves = [(a0, a1, b0, s), (a0, a1, s, b1)]
            counts = [(h, _count(Gn, *h, T)[0]) for h in halves]
        for hr, n_h in counts:
            stack.append((hr, n_h, depth + 1))
    found.sort(key=lambda z: (z.real, z.imag))
    if len(found) != N_tot:  # pragma: no cover
        raise RuntimeError("root count mismatch")
    return found


def _polish_complex(Gm, est):
    with mp.workdps(_DPS):
        z0 = mp.mpc(est.real, est.imag)
        try:
            z = mp.findroot(Gm, z0, solver="muller", verify=False, maxsteps=200)
        except Exception:  # pragma: no cover
            z = z0
        try:
            z = mp.findroot(Gm, z, verify=False, maxsteps=100)  # secant polish
        except Exception:  # pragma: no cover
            pass
        return complex(z)


# ---------------------------------------------------------------------------
# 12. exact Timoshenko span: lateral transfer matrix (docs/theory.md#field-equations)
# ---------------------------------------------------------------------------

def beam_properties(section, fluid):
    """Beam coefficients of a pipe section from its *input* data (docs/theory.md#field-equations).

    ``section`` needs ``inner_diameter``, ``wall_thickness`` or
    ``outer_diameter``, ``shear_coefficient`` (None: Cowper) and ``material``
    with ``density``, ``youngs_modulus``, ``poisson_ratio``, ``shear_modulus``
    (None: E/(2(1+nu))); ``fluid`` needs ``density`` and ``bulk_modulus``
    (duck typing: pipefsi's Section and Fluid qualify; only their inputs are
    read, every derived quantity is computed here).

    Returns dict with E, G, nu, kappa, At, Af, It, J = 2 It, EI, kGA, line mass
    m = rho_t At + rho_f Af [kg/m], rotary inertia r = rho_t It + rho_f If
    [kg m], rho_t, Ri, Ro (SI).
    """
    mat = section.material
    Ri = section.inner_diameter / 2
    Ro = Ri + (section.wall_thickness if section.wall_thickness is not None
               else (section.outer_diameter - section.inner_diameter) / 2)
    At = math.pi * (Ro ** 2 - Ri ** 2)
    Af = math.pi * Ri ** 2
    It = math.pi * (Ro ** 4 - Ri ** 4) / 4
    If = math.pi * Ri ** 4 / 4
    nu = mat.poisson_ratio
    G = mat.shear_modulus if mat.shear_modulus is not None else mat.youngs_modulus / (2 * (1 + nu))
    kappa = (section.shear_coefficient if section.shear_coefficient is not None
             else cowper_kappa(Ri, Ro, nu))
    return dict(E=mat.youngs_modulus, G=G, nu=nu, kappa=kappa, At=At, Af=Af, It=It, J=2 * It,
                EI=mat.youngs_modulus * It, kGA=kappa * G * At,
                m=mat.density * At + fluid.density * Af,
                r=mat.density * It + fluid.density * If, rho_t=mat.density, Ri=Ri, Ro=Ro)


# state of the x-z plane: (ux, theta_y, My, Fx); prescribed (zero) components
_PRESCRIBED = {"clamped": (0, 1), "pinned": (0, 2), "free": (2, 3)}


def expm_batch(A):
    """exp of a stack of small real matrices (..., k, k): scaling and squaring
    with a degree-18 Taylor polynomial, einsum only (no BLAS threads, which
    are slow for 4x4 matrices on a loaded machine).  Relative accuracy ~1e-15
    for the moderate norms here; used only to *bracket* roots (the roots
    themselves are polished with mpmath.expm at 30 digits)."""
    A = np.asarray(A, dtype=float)
    nrm = np.abs(A).sum(axis=-2).max(axis=-1)
    s = np.maximum(0, np.ceil(np.log2(np.maximum(nrm, 1e-300) / 0.5))).astype(int)
    X = A / (2.0 ** s)[..., None, None]
    eye = np.broadcast_to(np.eye(A.shape[-1]), A.shape)
    T = eye.copy()
    term = eye.copy()
    for k in range(1, 19):
        term = np.einsum("...ij,...jk->...ik", term, X) / k
        T = T + term
    for it in range(int(s.max(initial=0))):
        sq = np.einsum("...ij,...jk->...ik", T, T)
        T = np.where((it < s)[..., None, None], sq, T)
    return T


def _lateral_A(w, p, lib):
    """docs/theory.md#field-equations, x-z plane, in the order (ux, theta_y, My, Fx):
    ux' = theta_y + Fx/(kGA), theta_y' = My/EI, My' = -Fx - w^2 r theta_y,
    Fx' = -w^2 m ux.  ``w`` scalar (mp) or array (np, returns a stack)."""
    if lib == "mp":
        EI, kGA, m, r = (mp.mpf(float(p[k])) for k in ("EI", "kGA", "m", "r"))
        return mp.matrix([[0, 1, 0, 1 / kGA],
                          [0, 0, 1 / EI, 0],
                          [0, -w ** 2 * r, 0, -1],
                          [-w ** 2 * m, 0, 0, 0]])
    w = np.asarray(w, dtype=float)
    A = np.zeros(w.shape + (4, 4))
    A[..., 0, 1] = 1.0
    A[..., 0, 3] = 1 / p["kGA"]
    A[..., 1, 2] = 1 / p["EI"]
    A[..., 2, 1] = -w ** 2 * p["r"]
    A[..., 2, 3] = -1.0
    A[..., 3, 0] = -w ** 2 * p["m"]
    return A


def lateral_characteristic(f, p, L, end0, endL, tip_mass=0.0, lib="np"):
    """Boundary determinant of a uniform Timoshenko span (real for real f).

    ``p``: :func:`beam_properties`; L [m]; ends 'clamped', 'pinned' or 'free'.
    z = 0: the two components of ``_PRESCRIBED[end0]`` vanish, the other two
    are the unknowns.  z = L: the prescribed components of ``endL`` vanish;
    a point mass M [kg] at a free end gives (node rule of docs/theory.md#point-components,
    f = w^2 M u) My(L) = 0 and Fx(L) - w^2 M ux(L) = 0.  ``lib='np'``: f an
    array [Hz], vectorised; ``lib='mp'``: f one mp number, 30-digit expm.
    """
    if lib == "mp":
        w = 2 * mp.pi * f
        T = mp.expm(_lateral_A(w, p, "mp") * mp.mpf(float(L)))
        Mt = mp.mpf(float(tip_mass))
    else:  # vectorised over an array of f
        w = 2 * np.pi * np.asarray(f, dtype=float)
        T = expm_batch(_lateral_A(w, p, "np") * L)
        T = np.moveaxis(T, (-2, -1), (0, 1))     # T[i, j] -> array over f
        Mt = tip_mass
    free0 = [i for i in range(4) if i not in _PRESCRIBED[end0]]
    rows = []
    for i in _PRESCRIBED[endL]:
        if endL == "free" and i == 3 and tip_mass:
            rows.append([T[3, j] - w ** 2 * Mt * T[0, j] for j in free0])
        else:
            rows.append([T[i, j] for j in free0])
    return rows[0][0] * rows[1][1] - rows[0][1] * rows[1][0]


def first_order_drop(bl, L, p, end0, endL, tip_mass=0.0):
    """First-order Timoshenko correction eps of an Euler-Bernoulli mode.

    Rayleigh/Reissner perturbation of the Euler mode W(z), beta = bl/L
    (docs/theory.md#field-equations with r and 1/(kappa G At) small), primes = d/dz:

        eps = r int W'^2 / (m int W^2 + M W(L)^2)            rotary inertia
            + (E It/(kappa G At)) int W'''^2 / int W''^2      shear compliance

    so that w_T^2 = w_E^2 (1 - eps + O(eps^2)) and 1 - f_T/f_E = eps/2 + O(eps^2).
    For pinned ends eps = beta^2 (r/m + E It/(kappa G At)).  The Euler mode
    comes from the Euler transfer matrix (state W, W', W'', W'''), the
    integrals from 120-point Gauss-Legendre (exact to rounding for these
    smooth shapes).  A tip mass M adds E It W'''(L) = -w^2 M W(L).
    """
    beta = bl / L
    w2 = beta ** 4 * p["EI"] / p["m"]
    A = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [beta ** 4, 0, 0, 0]], dtype=float)
    TL = expm_batch(A * L)
    free0 = [i for i in range(4) if i not in _PRESCRIBED[end0]]
    rows = []
    for i in _PRESCRIBED[endL]:
        if endL == "free" and i == 3 and tip_mass:
            rows.append(p["EI"] * TL[3] + w2 * tip_mass * TL[0])
        else:
            rows.append(TL[i])
    B = np.array([[r[j] for j in free0] for r in rows])
    y0 = np.zeros(4)
    y0[free0] = np.linalg.svd(B)[2][-1]        # null vector of the 2x2 end condition
    gx, gw = np.polynomial.legendre.leggauss(120)
    z, wq = 0.5 * L * (gx + 1), 0.5 * L * gw
    Y = np.einsum("nij,j->ni", expm_batch(A[None] * z[:, None, None]), y0)
    WL = (TL @ y0)[0]
    I = [np.sum(wq * Y[:, k] ** 2) for k in range(4)]
    return (p["r"] * I[1] / (p["m"] * I[0] + tip_mass * WL ** 2)
            + p["EI"] / p["kGA"] * I[3] / I[2])


def scan_roots(char, f_max, n_scan=1200, f_lo=None):
    """All sign changes of ``char(f, lib)`` on (f_lo, f_max], polished at 30 digits.

    ``char(f_array, 'np')`` must be vectorised, ``char(x, 'mp')`` take one mp
    number.  The scan step (f_max / n_scan) must be far below the spacing of
    the roots (the callers' cases have >= 100 steps between roots); each
    bracket is refined with the bracketing Illinois method in mpmath.  Hz.
    """
    f_lo = f_max * 1e-3 if f_lo is None else f_lo
    fg = np.linspace(f_lo, f_max, n_scan)
    d = char(fg, "np")
    idx = np.flatnonzero(np.sign(d[1:]) * np.sign(d[:-1]) < 0)
    roots = []
    with mp.workdps(30):
        for i in idx:
            a, b = mp.mpf(float(fg[i])), mp.mpf(float(fg[i + 1]))
            r = mp.findroot(lambda x: char(x, "mp"), (a, b), solver="illinois", maxsteps=200)
            if not a <= r <= b:  # pragma: no cover - Illinois stays in its bracket
                raise RuntimeError(f"root {r} left its bracket [{a}, {b}]")
            roots.append(float(r))
    return np.array(roots)


# ---------------------------------------------------------------------------
# 13. Delft Hydraulics "Problem A": exact axial 4-equation block (sec. 3.3)
# ---------------------------------------------------------------------------

DELFT_A = dict(L=20.0, Ri=0.3985, e=0.008, E=210e9, nu=0.3, rho_t=7900.0, K=2.1e9, rho_f=1000.0)
"""Data of Delft Hydraulics benchmark Problem A (docs/theory.md#references;
Tijsseling 1996, J. Fluids Struct. 10:109-146): L [m], inner radius Ri [m],
wall e [m], E [Pa], nu, rho_t [kg/m^3], K [Pa], rho_f [kg/m^3]."""


def delft_coefficients(wall, lib, data=None):
    """Axial-block coefficients of docs/theory.md#field-equations ('thin' Tijsseling or
    'thick' Lame wall) for the Delft pipe (``data``, default :data:`DELFT_A`),
    as floats (``lib='np'``) or mp numbers (``'mp'``)."""
    d = DELFT_A if data is None else data
    cv = (lambda x: mp.mpf(float(x))) if lib == "mp" else float
    pi = mp.pi if lib == "mp" else math.pi
    Ri, e, E, nu, K = (cv(d[k]) for k in ("Ri", "e", "E", "nu", "K"))
    Ro = Ri + e
    Af = pi * Ri ** 2
    if wall == "thin":
        At = 2 * pi * Ri * e
        alpha = nu * Ri / (E * e)
        inv_Ke = 1 / K + 2 * Ri / (E * e)
    else:
        At = pi * (Ro ** 2 - Ri ** 2)
        alpha = 2 * nu * Af / (E * At)
        inv_Ke = 1 / K + (2 / E) * ((Ro ** 2 + Ri ** 2) / (Ro ** 2 - Ri ** 2) + nu)
    return dict(Af=Af, At=At, alpha=alpha, inv_Ke=inv_Ke, E=E,
                rho_t=cv(d["rho_t"]), rho_f=cv(d["rho_f"]))


def axial_transfer_matrix(f, z, wall, lib, data=None):
    """Field matrix T(z) of the axial block in the state y = (uz, w, N, P), with
    w the absolute liquid displacement and N = Fz + Af P the wall force
    (docs/theory.md#field-equations, transcribed):
        uz' = N/(E At) - alpha P,   w' = (alpha/Af) N - P/Ke,
        N'  = Fz' + Af P' = -w^2 rho_t At uz,   P' = w^2 rho_f w.
    f [Hz], z [m].  Returns (T, coefficients)."""
    c = delft_coefficients(wall, lib, data)
    if lib == "mp":
        w = 2 * mp.pi * f
        A = mp.matrix([[0, 0, 1 / (c["E"] * c["At"]), -c["alpha"]],
                       [0, 0, c["alpha"] / c["Af"], -c["inv_Ke"]],
                       [-w ** 2 * c["rho_t"] * c["At"], 0, 0, 0],
                       [0, w ** 2 * c["rho_f"], 0, 0]])
        return mp.expm(A * mp.mpf(float(z))), c
    w = 2 * math.pi * f
    A = np.array([[0, 0, 1 / (c["E"] * c["At"]), -c["alpha"]],
                  [0, 0, c["alpha"] / c["Af"], -c["inv_Ke"]],
                  [-w ** 2 * c["rho_t"] * c["At"], 0, 0, 0],
                  [0, w ** 2 * c["rho_f"], 0, 0]])
    lam, V = np.linalg.eig(A * z)   # distinct eigenvalues +-j w z/c_F, +-j w z/c_S
    return np.real(V @ np.diag(np.exp(lam)) @ np.linalg.inv(V)), c


def delft_end_rows(T, c, valve):
    """Conditions at z = L on y0 = (0, w0, N0, P0): rows over (w0, N0, P0).
    anchored closed valve: uz = 0, zeta = 0 -> w = 0;
    free closed valve (massless): zeta = 0 -> w - uz = 0, total force
    Fz = N - Af P = (external force on the node)."""
    if valve == "anchored":
        return [[T[0, j] for j in (1, 2, 3)], [T[1, j] for j in (1, 2, 3)]]
    return [[T[1, j] - T[0, j] for j in (1, 2, 3)],
            [T[2, j] - c["Af"] * T[3, j] for j in (1, 2, 3)]]


def delft_characteristic(f, valve, wall, lib, data=None):
    """Boundary determinant of Problem A: z = 0 anchored (uz = 0) at the
    reservoir (P = 0), unknowns (w0, N0); valve 'anchored' or 'free'."""
    d = DELFT_A if data is None else data
    T, c = axial_transfer_matrix(f, d["L"], wall, lib, d)
    rows = delft_end_rows(T, c, valve)
    return rows[0][0] * rows[1][1] - rows[0][1] * rows[1][0]


def delft_problem_a_frequencies(valve, wall, f_max, n_scan=3000, data=None):
    """Axial natural frequencies [Hz] of Delft Problem A up to f_max [Hz].

    Reservoir (P = 0, pipe anchored) at z = 0, closed valve at z = L,
    ``valve`` 'anchored' or 'free' (axially).  Source: Delft Hydraulics Problem A, docs/theory.md#references
    (data), docs/theory.md#field-equations (model).  A sign-change scan with ``n_scan``
    points (default: step 0.05 Hz at 150 Hz; the roots are >= 9 Hz apart)
    brackets every root, each polished at 30 digits.
    """
    fg = np.linspace(f_max * 1e-3, f_max, n_scan)
    d = np.array([delft_characteristic(f, valve, wall, "np", data) for f in fg])
    idx = np.flatnonzero(np.sign(d[1:]) * np.sign(d[:-1]) < 0)
    out = []
    with mp.workdps(30):
        for i in idx:
            a, b = mp.mpf(float(fg[i])), mp.mpf(float(fg[i + 1]))
            r = mp.findroot(lambda x: delft_characteristic(x, valve, wall, "mp", data), (a, b),
                            solver="illinois", maxsteps=200)
            if not a <= r <= b:  # pragma: no cover - Illinois stays in its bracket
                raise RuntimeError(f"root {r} left its bracket [{a}, {b}]")
            out.append(float(r))
    return np.array(out)


def delft_problem_a_response(f, valve, excite, z_out, data=None):
    """Forced response of Delft Problem A (thin wall) at 30 digits.

    ``excite``: 'A:p' (unit pressure at the reservoir, P(0) = 1) or 'B:fz'
    (unit axial force on the free valve, P(0) = 0); f [Hz]; z_out positions
    [m].  Returns ({z: [uz, w, N, P] as complex}, coefficients).
    """
    d = DELFT_A if data is None else data
    with mp.workdps(30):
        f = mp.mpf(float(f))
        T, c = axial_transfer_matrix(f, d["L"], "thin", "mp", d)
        rows = delft_end_rows(T, c, valve)
        M = mp.matrix([[rows[0][0], rows[0][1]], [rows[1][0], rows[1][1]]])
        if excite == "A:p":
            x = mp.lu_solve(M, mp.matrix([-rows[0][2], -rows[1][2]]))
            y0 = mp.matrix([0, x[0], x[1], 1])
        elif excite == "B:fz":
            x = mp.lu_solve(M, mp.matrix([0, 1]))
            y0 = mp.matrix([0, x[0], x[1], 0])
        else:
            raise ValueError(excite)
        out = {}
        for z in z_out:
            Tz, _ = axial_transfer_matrix(f, z, "thin", "mp", d)
            y = Tz * y0
            out[z] = [complex(v) for v in y]
        return out, c
