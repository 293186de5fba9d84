"""Tests of the closed-form oracles in closed_forms.py.

Each oracle is checked against (a) the numbers quoted in
docs/theory.md or its published references, (b) limiting cases, and (c) for the
transcendental problems, an independent brute-force discretisation written
here (finite elements of the 1-D wave equation / Euler beam) that shares no
code with the oracle.  Tolerances are justified next to each assertion.
"""

import math
import os
import sys

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sps
import scipy.sparse.linalg as spla

try:  # package import, as pytest collects tests/oracles (it has __init__.py)
    from . import closed_forms as cf
except ImportError:  # run as a plain script / from this folder
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import closed_forms as cf  # noqa: E402

# ---------------------------------------------------------------------------
# data
# ---------------------------------------------------------------------------

# seed pipe (docs/theory.md#closed-form-limits, docs/theory.md#closed-form-limits): steel, oil
SEED = dict(Ri=8.25e-3, e=1.2e-3, nu=0.3, rho_t=7850.0, K=1.4e9, rho_f=870.0)
# Delft Hydraulics Problem A (docs/theory.md#references)
DELFT = dict(Ri=0.3985, e=8e-3, E=210e9, nu=0.3, rho_t=7900.0, K=2.1e9, rho_f=1000.0)

AF = 1e-4       # m^2, generic flow area for liquid-network tests
C0 = 1000.0     # m/s
RHO = 870.0     # kg/m^3


# ---------------------------------------------------------------------------
# brute-force helpers (independent discretisations)
# ---------------------------------------------------------------------------

def _bar(n, l, stiff, mass):
    """Linear 2-node elements of a uniform 1-D bar/duct: (K, M) for n elements,
    stiff = EA (or A/rho), mass = rho A (or A/(rho c^2)) per unit length."""
    h = l / n
    K = np.zeros((n + 1, n + 1))
    M = np.zeros((n + 1, n + 1))
    ke = stiff / h * np.array([[1.0, -1.0], [-1.0, 1.0]])
    me = mass * h / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
    for i in range(n):
        K[i:i + 2, i:i + 2] += ke
        M[i:i + 2, i:i + 2] += me
    return K, M


def _lowest_freqs(K, M, k=30):
    """Lowest k natural frequencies [Hz] of (K - w^2 M) x = 0, K, M symmetric.
    Sparse shift-invert Lanczos (sigma slightly below 0, so a singular K is
    fine); it avoids multithreaded dense LAPACK, which is erratically slow on
    a loaded machine. Dense fallback for small systems."""
    n = K.shape[0]
    if n <= k + 2:
        w2 = sla.eigh(K, M, eigvals_only=True)
    else:
        scale = abs(K).max() / abs(M).max()
        w2 = spla.eigsh(sps.csc_matrix(K), k=k, M=sps.csc_matrix(M), sigma=-1e-6 * scale,
                        which="LM", return_eigenvectors=False)
    return np.sort(np.sqrt(np.abs(w2))) / (2 * math.pi)


def _network_fe(branches, c, n_per_m):
    """Pressure FE of a one-junction duct network: weak form of
    (A/rho) P'' + omega^2 A/(rho c^2) P = 0; closed end natural (Q = 0), open
    end P = 0 (Dirichlet). Junction = global dof 0. rho cancels (set 1).
    Returns sorted f [Hz]."""
    dofs = 1
    maps = []
    for b in branches:
        n = max(2, int(round(n_per_m * b["length"])))
        idx = [0] + list(range(dofs, dofs + n))
        dofs += n
        maps.append((b, n, idx))
    K = np.zeros((dofs, dofs))
    M = np.zeros((dofs, dofs))
    fixed = []
    for b, n, idx in maps:
        Kb, Mb = _bar(n, b["length"], b["area"], b["area"] / c ** 2)
        ix = np.ix_(idx, idx)
        K[ix] += Kb
        M[ix] += Mb
        if b["end"] == "open":
            fixed.append(idx[-1])
    free = [i for i in range(dofs) if i not in fixed]
    return _lowest_freqs(K[np.ix_(free, free)], M[np.ix_(free, free)])


def _richardson(fc, ff):
    """h^2-convergent FE: (4 f_fine - f_coarse)/3 (mesh halved)."""
    n = min(len(fc), len(ff))
    return (4.0 * ff[:n] - fc[:n]) / 3.0


# ---------------------------------------------------------------------------
# 1. Skalak
# ---------------------------------------------------------------------------

def test_skalak_seed_pipe_E207():
    """docs/theory.md#closed-form-limits / docs/theory.md#closed-form-limits quote 1213.10 and 5156.06 m/s for the
    seed pipe. They are reproduced by E = 207 GPa (the seed's steel, also its
    Table 4 middle value) with rho_t = 7850, to the quoted 2 decimals
    (tolerance 0.005 m/s = half a unit in the last quoted digit)."""
    cF, cS = cf.skalak_wave_speeds(SEED["Ri"], SEED["e"], 207e9, SEED["nu"],
                                   SEED["rho_t"], SEED["K"], SEED["rho_f"])
    assert abs(cF - 1213.10) < 0.005
    assert abs(cS - 5156.06) < 0.005


def test_skalak_seed_pipe_E210_does_not_match():
    """E = 210 GPa gives 1213.85 / 5192.99 m/s: not the quoted values."""
    cF, cS = cf.skalak_wave_speeds(SEED["Ri"], SEED["e"], 210e9, SEED["nu"],
                                   SEED["rho_t"], SEED["K"], SEED["rho_f"])
    assert abs(cF - 1213.10) > 0.5 and abs(cS - 5156.06) > 30


def test_skalak_delft_problem_A():
    """Delft Hydraulics Problem A, docs/theory.md#references [LIT]: 1024.7 and 5280.5 m/s (quoted to 0.1 m/s, so
    tolerance 0.05); Korteweg 1025.7 m/s."""
    cF, cS = cf.skalak_wave_speeds(**DELFT)
    assert abs(cF - 1024.7) < 0.05
    assert abs(cS - 5280.5) < 0.05
    ck = cf.korteweg_wave_speed(DELFT["Ri"], DELFT["e"], DELFT["E"], DELFT["K"], DELFT["rho_f"])
    assert abs(ck - 1025.7) < 0.05


def test_skalak_no_poisson_limit():
    """nu = 0 decouples: cF = Korteweg speed, cS = sqrt(E/rho_t) (rounding only)."""
    d = dict(DELFT, nu=0.0)
    cF, cS = cf.skalak_wave_speeds(**d)
    ck = cf.korteweg_wave_speed(d["Ri"], d["e"], d["E"], d["K"], d["rho_f"])
    assert cF == pytest.approx(ck, rel=1e-14)
    assert cS == pytest.approx(math.sqrt(d["E"] / d["rho_t"]), rel=1e-14)


# ---------------------------------------------------------------------------
# 2. 4-equation model
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("pipe", [dict(SEED, E=207e9), DELFT])
def test_4eq_thin_equals_skalak(pipe):
    """docs/theory.md#field-equations: the thin option must reproduce the literature exactly;
    both are computed at 40 digits, so agreement to 1e-14 (double rounding)."""
    Ro = pipe["Ri"] + pipe["e"]
    a = cf.axial_4eq_wave_speeds(pipe["Ri"], Ro, pipe["E"], pipe["nu"], pipe["rho_t"],
                                 pipe["K"], pipe["rho_f"], wall="thin")
    b = cf.skalak_wave_speeds(**pipe)
    assert a == pytest.approx(b, rel=1e-14)


def test_4eq_thick_vs_thin_delft():
    """docs/theory.md#field-equations: thick and thin differ 'by about 0.4 % for Ri/e = 50'.
    Delft Ri/e = 49.8: fluid-like speed differs by 0.40 % (thick is slower),
    structural speed by 0.04 %."""
    Ro = DELFT["Ri"] + DELFT["e"]
    th = cf.axial_4eq_wave_speeds(DELFT["Ri"], Ro, DELFT["E"], DELFT["nu"], DELFT["rho_t"],
                                  DELFT["K"], DELFT["rho_f"], wall="thick")
    tn = cf.axial_4eq_wave_speeds(DELFT["Ri"], Ro, DELFT["E"], DELFT["nu"], DELFT["rho_t"],
                                  DELFT["K"], DELFT["rho_f"], wall="thin")
    rel = (tn[0] - th[0]) / tn[0]
    assert 0.003 < rel < 0.005
    assert abs(tn[1] - th[1]) / tn[1] < 1e-3


def _axial_A(omega, Ri, Ro, E, nu, rho_t, K, rho_f):
    """4x4 field matrix of docs/theory.md#field-equations in the recommended state (uz, Fz, P, zeta),
    transcribed line by line (thick wall)."""
    Af = math.pi * Ri ** 2
    At = math.pi * (Ro ** 2 - Ri ** 2)
    alpha = 2 * nu * Af / (E * At)
    invKe = 1 / K + (2 / E) * ((Ro ** 2 + Ri ** 2) / (Ro ** 2 - Ri ** 2) + nu)
    w2 = omega ** 2
    A = np.zeros((4, 4))
    # N = Fz + Af P ; w = uz + zeta/Af
    # uz' = N/(E At) - alpha P
    A[0] = [0, 1 / (E * At), Af / (E * At) - alpha, 0]
    # Fz' = -w^2 (rho_t At uz + rho_f Af w)
    A[1] = [-w2 * (rho_t * At + rho_f * Af), 0, 0, -w2 * rho_f]
    # P' = w^2 rho_f w
    A[2] = [w2 * rho_f, 0, 0, w2 * rho_f / Af]
    # zeta' = Af (w' - uz'),  w' = (alpha/Af) N - P/Ke
    wp = np.array([0, alpha / Af, alpha - invKe, 0])
    A[3] = Af * (wp - A[0])
    return A


def test_4eq_speeds_equal_eigenvalues_of_field_matrix():
    """docs/theory.md#field-equations: eigenvalues of the field matrix are +-j omega/c. The 4x4
    is assembled independently of the 2x2 reduction in the oracle; numpy's
    eig on a matrix with entries spanning 1e-12..1e8 is good to ~1e-9."""
    p = dict(Ri=8.25e-3, Ro=9.45e-3, E=207e9, nu=0.3, rho_t=7850.0, K=1.4e9, rho_f=870.0)
    omega = 2 * math.pi * 100.0
    lam = np.linalg.eigvals(_axial_A(omega, **p))
    speeds = np.sort(omega / np.abs(lam.imag))
    assert np.allclose(lam.real, 0, atol=1e-9 * np.abs(lam).max())
    c_small, c_large = cf.axial_4eq_wave_speeds(**p)
    assert speeds[0] == pytest.approx(c_small, rel=1e-9)
    assert speeds[1] == pytest.approx(c_small, rel=1e-9)
    assert speeds[2] == pytest.approx(c_large, rel=1e-9)
    assert speeds[3] == pytest.approx(c_large, rel=1e-9)


def test_4eq_Ke_override_nu0():
    """With nu = 0 and a given Ke the speeds are exactly sqrt(Ke/rho_f) and
    sqrt(E/rho_t) (FDLL200 data: 1000 m/s each)."""
    a = cf.axial_4eq_wave_speeds(0.09, 0.1, 1e10, 0.0, 1e4, 2e9, 1000.0, Ke=1.0e9)
    assert a == pytest.approx((1000.0, 1000.0), rel=1e-14)


# ---------------------------------------------------------------------------
# 3.-4. beams
# ---------------------------------------------------------------------------

def _tube(Ri, Ro):
    return math.pi * (Ro ** 2 - Ri ** 2), math.pi * (Ro ** 4 - Ri ** 4) / 4


def test_cowper_limits():
    """Cowper 1966: solid circle 6(1+nu)/(7+6nu); thin tube 2(1+nu)/(4+3nu)."""
    nu = 0.3
    assert cf.cowper_kappa(0.0, 1.0, nu) == pytest.approx(6 * 1.3 / (7 + 1.8), rel=1e-15)
    assert cf.cowper_kappa(1 - 1e-7, 1.0, nu) == pytest.approx(2 * 1.3 / (4 + 0.9), rel=1e-6)


def test_euler_beta_L_table():
    """docs/theory.md#references (Thomson App. D), quoted to 4 decimals (tol 5e-5)."""
    tab = {
        "clamped-clamped": [4.7300, 7.8532, 10.9956],
        "free-free": [4.7300, 7.8532, 10.9956],
        "clamped-free": [1.8751, 4.6941, 7.8548],
        "pinned-pinned": [math.pi, 2 * math.pi, 3 * math.pi],
    }
    for ends, ref in tab.items():
        assert np.allclose(cf.euler_beta_L(ends, 3), ref, atol=5e-5), ends
    # clamped-pinned, Blevins Tab. 8-1: 3.9266, 7.0686, 10.2102
    assert np.allclose(cf.euler_beta_L("clamped-pinned", 3), [3.9266, 7.0686, 10.2102], atol=5e-5)


def test_timoshenko_residual_and_branch():
    """Returned omega^2 solves the docs/theory.md#closed-form-limits biquadratic (relative residual
    at double rounding) and is the lower root (below Euler-Bernoulli)."""
    E, nu, rho = 2e11, 0.3, 7800.0
    Ri, Ro, L = 0.04875, 0.05125, 0.5
    At, It = _tube(Ri, Ro)
    G = E / (2 * (1 + nu)); kap = cf.cowper_kappa(Ri, Ro, nu)
    m, r = rho * At, rho * It
    f = cf.timoshenko_ss_frequencies(L, 6, E, G, kap, It, At, m, r)
    for n, fn in enumerate(f, 1):
        k = n * math.pi / L; w2 = (2 * math.pi * fn) ** 2; a = kap * G * At
        lhs = (a * k ** 2 - w2 * m) * (E * It * k ** 2 + a - w2 * r)
        rhs = (a * k) ** 2
        assert abs(lhs - rhs) / rhs < 1e-9  # cancellation of O(1e3) terms
        assert fn < cf.euler_frequencies(n * math.pi, L, E * It, m)


def test_timoshenko_slender_limit_first_order():
    """Slender beam: series of the lower root of the biquadratic in eps = k^2,
    with u = r/m, v = E It/(kappa G At) (derived with sympy):
        f_T/f_EB = 1 - eps (u + v)/2 + eps^2 (3u^2 + 10uv + 3v^2)/8 + O(eps^3).
    L/radius = 400 -> eps (u+v) = 1.8e-4 n^2; the remainder is O((eps (u+v))^3),
    tolerance 5 (eps (u+v))^3 (1e-11 for n = 1, 4e-9 for n = 3)."""
    E, nu, rho = 2e11, 0.3, 7800.0
    Ri, Ro, L = 0.04875, 0.05125, 20.0
    At, It = _tube(Ri, Ro)
    G = E / (2 * (1 + nu)); kap = cf.cowper_kappa(Ri, Ro, nu)
    m, r = rho * At, rho * It
    f = cf.timoshenko_ss_frequencies(L, 3, E, G, kap, It, At, m, r)
    for n in (1, 2, 3):
        k = n * math.pi / L
        feb = cf.euler_frequencies(n * math.pi, L, E * It, m)
        u, v, eps = r / m, E * It / (kap * G * At), k ** 2
        pred = 1 - eps * (u + v) / 2 + eps ** 2 * (3 * u * u + 10 * u * v + 3 * v * v) / 8
        assert f[n - 1] / feb == pytest.approx(pred, abs=5 * (eps * (u + v)) ** 3)
        assert abs(f[n - 1] / feb - 1) > 1e-5   # the correction itself is visible


def test_timoshenko_vs_shell_code_aster_v2_02_153():
    """code_aster V2.02.153, docs/theory.md#references [SRC]: simply supported empty pipe, shell theory
    272.118 Hz. Timoshenko gives 271.685 Hz (-0.16 %); the source says
    'within about 1 %' -> tolerance 1 %."""
    E, nu, rho = 2e11, 0.3, 7800.0
    Ri, Ro = 0.05 - 0.00125, 0.05 + 0.00125
    At, It = _tube(Ri, Ro)
    f1 = cf.timoshenko_ss_frequencies(1.0, 1, E, E / 2.6, cf.cowper_kappa(Ri, Ro, nu),
                                      It, At, rho * At, rho * It)[0]
    assert abs(f1 - 272.118) / 272.118 < 0.01
    assert f1 == pytest.approx(271.6847, abs=1e-3)  # regression of this oracle


def test_timoshenko_transfer_matrix_ss():
    """Independent check from the field equations of docs/theory.md#field-equations (x-z plane,
    state ux, thy, My, Fx): T = expm(A L); simply supported ends (ux = My = 0)
    need det T[[0,2]][:,[1,3]] = 0. It changes sign across each oracle
    frequency (+-1e-6 relative)."""
    E, nu, rho, rf = 2e11, 0.3, 7800.0, 870.0
    Ri, Ro, L = 0.0085, 0.0105, 0.6
    At, It = _tube(Ri, Ro)
    Af, If = math.pi * Ri ** 2, math.pi * Ri ** 4 / 4
    G = E / (2 * (1 + nu)); kap = cf.cowper_kappa(Ri, Ro, nu)
    m, r = rho * At + rf * Af, rho * It + rf * If
    # scaled so that all entries are O(1): u in mm, F in N etc. not needed at
    # these low lambda*L; L is short so expm stays accurate

    def det(f):
        w2 = (2 * math.pi * f) ** 2
        A = np.array([[0, 1, 0, 1 / (kap * G * At)],
                      [0, 0, 1 / (E * It), 0],
                      [0, -w2 * r, 0, -1],
                      [-w2 * m, 0, 0, 0]])
        T = sla.expm(A * L)
        return np.linalg.det(T[np.ix_([0, 2], [1, 3])])

    for fn in cf.timoshenko_ss_frequencies(L, 3, E, G, kap, It, At, m, r):
        assert det(fn * (1 - 1e-6)) * det(fn * (1 + 1e-6)) < 0


# ---------------------------------------------------------------------------
# 5. FDLL200
# ---------------------------------------------------------------------------

def test_fdll200_first_root():
    """code_aster FDLL200, docs/theory.md#references [SRC]: 157.93981 Hz (quoted to 1e-5 Hz; tol 5e-6)."""
    f = cf.fdll200_frequencies(1000.0)
    assert abs(f[0] - 157.93981) < 5e-6


def test_fdll200_families():
    """The general secular-function solver equals the two closed-form families
    atan r + n pi, pi - atan r + n pi up to 5 kHz (both 30-digit: 1e-12)."""
    a = cf.fdll200_frequencies(5000.0)
    b = cf.fdll200_families(5000.0)
    assert len(a) == len(b) == 20
    assert np.allclose(a, b, rtol=1e-12)
    assert b[1] == pytest.approx(342.0601932649, rel=1e-11)


def _fdll_fe(L, At, Af, E, rho_t, rho_f, c_f, n):
    """Two-field FE (docs/theory.md#energy-form energy form, nu = 0): wall rod uz
    (E At, rho_t At), liquid rod in absolute displacement w (strain energy
    1/2 Af Ke w'^2, kinetic 1/2 rho_f Af w_dot^2). z=0: uz = 0 (clamped);
    liquid free (P = -Ke w' = 0 natural: reservoir). z=L: cap -> w = uz
    (shared dof), no other condition (free, massless cap)."""
    Kw, Mw = _bar(n, L, E * At, rho_t * At)
    Kl, Ml = _bar(n, L, rho_f * c_f ** 2 * Af, rho_f * Af)
    N = 2 * (n + 1) - 1
    K = np.zeros((N, N)); M = np.zeros((N, N))
    iw = list(range(n + 1))                       # wall 0..n
    il = list(range(n + 1, 2 * n + 1)) + [n]      # liquid 0..n-1 then tied to wall n
    K[np.ix_(iw, iw)] += Kw; M[np.ix_(iw, iw)] += Mw
    K[np.ix_(il, il)] += Kl; M[np.ix_(il, il)] += Ml
    free = list(range(1, N))                      # wall node 0 clamped
    return _lowest_freqs(K[np.ix_(free, free)], M[np.ix_(free, free)])


def test_fdll200_fe_brute_force_and_not_cot():
    """Independent FE (Richardson, 150/300 elements; error after extrapolation
    ~(kh)^4 < 1e-7 up to 1.5 kHz, tol 1e-6) reproduces the tan-roots; the
    'cot' reading of the equation (first root 92.06 Hz) is not a mode."""
    d = cf.FDLL200
    At = math.pi * (d["Ro"] ** 2 - d["Ri"] ** 2); Af = math.pi * d["Ri"] ** 2
    ref = cf.fdll200_frequencies(1500.0)
    fe = _richardson(_fdll_fe(d["L"], At, Af, d["E"], d["rho_t"], d["rho_f"], d["c_f"], 150),
                     _fdll_fe(d["L"], At, Af, d["E"], d["rho_t"], d["rho_f"], d["c_f"], 300))
    assert np.allclose(fe[:len(ref)], ref, rtol=1e-6)
    r = math.sqrt(At / Af * d["E"] / (d["rho_f"] * d["c_f"] ** 2))
    f_cot = math.atan(1 / r) * d["c_f"] / (2 * math.pi * d["L"])
    assert f_cot == pytest.approx(92.06019, abs=1e-4)
    assert np.min(np.abs(fe - f_cot)) > 50.0


@pytest.mark.parametrize("ct_over_cf", [1.3, 1.5])
def test_clamped_open_free_closed_unequal_speeds_fe(ct_over_cf):
    """General version with c_t != c_f against the same FE. ct/cf = 1.5 makes
    a wall clamped-clamped mode (a = pi) coincide with a liquid open-closed
    mode (b = 3 pi/2) at 750 Hz: the cap-at-rest mode hidden by the secular
    form must be present (once)."""
    L, cfl, rf = 1.0, 1000.0, 1000.0
    At, Af = 0.006, 0.025
    rt = 7800.0
    E = rt * (ct_over_cf * cfl) ** 2
    ref, mult = cf.clamped_open_free_closed_frequencies(L, At, Af, E, rt, rf, cfl, 1800.0,
                                                        return_multiplicity=True)
    ref_all = cf.clamped_open_free_closed_frequencies(L, At, Af, E, rt, rf, cfl, 1800.0)
    fe = _richardson(_fdll_fe(L, At, Af, E, rt, rf, cfl, 150),
                     _fdll_fe(L, At, Af, E, rt, rf, cfl, 300))
    assert np.allclose(fe[:len(ref_all)], ref_all, rtol=2e-6)
    assert fe[len(ref_all)] > 1800.0
    if ct_over_cf == 1.5:
        assert np.any(np.abs(ref - 750.0) < 1e-9)
        assert np.all(mult == 1)


# ---------------------------------------------------------------------------
# 6. liquid column
# ---------------------------------------------------------------------------

def test_liquid_column_formulas():
    """docs/theory.md#closed-form-limits closed forms, exact."""
    assert np.allclose(cf.liquid_column_frequencies(2.0, 1200.0, ("closed", "closed"), 1500.0),
                       [300, 600, 900, 1200, 1500])
    assert np.allclose(cf.liquid_column_frequencies(2.0, 1200.0, ("open", "closed"), 1000.0),
                       [150, 450, 750])
    assert np.allclose(cf.liquid_column_frequencies(2.0, 1200.0, ("closed", "open"), 1000.0),
                       [150, 450, 750])
    assert np.allclose(cf.liquid_column_frequencies(2.0, 1200.0, ("open", "open"), n_max=2),
                       [300, 600])


def test_liquid_column_fe():
    """FE of the single duct (two 'branches' of a network = one column)."""
    L = 1.3
    for ends in (("closed", "closed"), ("open", "closed"), ("open", "open")):
        br = [dict(length=0.5, area=AF, end=ends[0]), dict(length=L - 0.5, area=AF, end=ends[1])]
        # Richardson on 120/240 elements per metre: residual ~3e-9 (measured)
        fe = _richardson(_network_fe(br, C0, 120), _network_fe(br, C0, 240))
        ref = cf.liquid_column_frequencies(L, C0, ends, 1500.0)
        assert np.allclose(fe[fe > 1.0][:len(ref)], ref, rtol=1e-6), ends


# ---------------------------------------------------------------------------
# 7. accumulator
# ---------------------------------------------------------------------------

def test_accumulator_limits():
    """docs/theory.md#closed-form-limits: C -> 0 quarter-wave, C -> inf half-wave (plus the
    Helmholtz mode omega^2 = Af/(rho L C) -> 0).  With gamma = C Ke/(Af L):
    roots move by ~ gamma (small C) or ~ 1/gamma (large C); tolerances follow."""
    L = 1.0
    f_small = cf.accumulator_on_column_frequencies(L, C0, RHO, AF, 1e-22, 2000.0)
    assert np.allclose(f_small, cf.liquid_column_frequencies(L, C0, ("open", "closed"), 2000.0),
                       rtol=1e-8)  # gamma = 8.7e-10
    f_large = cf.accumulator_on_column_frequencies(L, C0, RHO, AF, 1e-7, 1900.0)
    gam = 1e-7 * RHO * C0 ** 2 / (AF * L)      # 8.7e5
    helm = math.sqrt(AF / (RHO * L * 1e-7)) / (2 * math.pi)
    # Helmholtz: x^2 = 1/gamma (1 + x^2/3 + ...)^-1 -> relative error ~ 1/(6 gamma)
    assert f_large[0] == pytest.approx(helm, rel=1e-6)
    # half-wave: x = n pi + 1/(gamma n pi) + ...
    assert np.allclose(f_large[1:], cf.liquid_column_frequencies(L, C0, ("closed", "closed"), 1900.0),
                       rtol=1e-6)
    assert cf.accumulator_on_column_frequencies(L, C0, RHO, AF, 0.0, 300.0) == \
        pytest.approx([250.0], rel=1e-14)


def test_accumulator_equation_and_fe():
    """Roots satisfy cos kL - (omega C rho c/Af) sin kL = 0, and agree with a
    pressure FE where the compliance C enters the mass matrix at z = L
    (boundary term -j omega Q, Q = j omega C P)."""
    L, C = 1.2, 2e-13
    f = cf.accumulator_on_column_frequencies(L, C0, RHO, AF, C, 1500.0)
    for fn in f:
        w = 2 * math.pi * fn; k = w / C0
        assert abs(math.cos(k * L) - w * C * RHO * C0 / AF * math.sin(k * L)) < 1e-12

    def fe(n):
        K, M = _bar(n, L, AF / RHO, AF / (RHO * C0 ** 2))
        M[-1, -1] += C
        K, M = K[1:, 1:], M[1:, 1:]  # P(0) = 0
        return _lowest_freqs(K, M)
    ff = _richardson(fe(200), fe(400))
    assert np.allclose(ff[:len(f)], f, rtol=1e-6)
    assert ff[len(f)] > 1500.0


# ---------------------------------------------------------------------------
# 8. branched network
# ---------------------------------------------------------------------------

def test_network_two_identical_closed_branches():
    """Two closed branches 0.5 m = closed-closed column of 1 m: all n c/(2L).
    The odd modes (500, 1500, 2500 Hz) have P = 0 at the junction and are
    poles of both tan terms: hidden by sum Y = 0, recovered as simple roots."""
    br = [dict(length=0.5, area=AF, end="closed")] * 2
    f, m = cf.branched_network_frequencies(br, RHO, C0, 2600.0, return_multiplicity=True)
    assert np.allclose(f, [500, 1000, 1500, 2000, 2500], rtol=1e-14)
    assert list(m) == [1, 1, 1, 1, 1]


def test_network_three_identical_closed_branches_multiplicity():
    """Three identical closed branches: at k l = pi/2 + n pi three tan poles
    coincide -> double root (2 independent junction-node modes); at k l = n pi
    the symmetric modes."""
    br = [dict(length=0.5, area=AF, end="closed")] * 3
    f = cf.branched_network_frequencies(br, RHO, C0, 2600.0)
    assert np.allclose(f, [500, 500, 1000, 1500, 1500, 2000, 2500, 2500], rtol=1e-14)


def test_network_open_plus_closed_is_column():
    """open 0.3 m + closed 0.8 m = open-closed column of 1.1 m."""
    br = [dict(length=0.3, area=AF, end="open"), dict(length=0.8, area=AF, end="closed")]
    f = cf.branched_network_frequencies(br, RHO, C0, 2000.0)
    assert np.allclose(f, cf.liquid_column_frequencies(1.1, C0, ("open", "closed"), 2000.0),
                       rtol=1e-12)


@pytest.mark.parametrize("br", [
    # asymmetric, mixed areas and ends
    [dict(length=0.37, area=1.0e-4, end="closed"), dict(length=0.81, area=2.5e-4, end="open"),
     dict(length=0.55, area=0.6e-4, end="closed")],
    # symmetric: two identical closed + one open (junction-node modes) and a
    # closed branch of half length (its poles coincide with some of theirs)
    [dict(length=0.6, area=1e-4, end="closed"), dict(length=0.6, area=1e-4, end="closed"),
     dict(length=0.3, area=1.7e-4, end="closed"), dict(length=0.45, area=0.8e-4, end="open")],
    # all closed, identical pairs, different areas
    [dict(length=0.4, area=1e-4, end="closed"), dict(length=0.4, area=3e-4, end="closed"),
     dict(length=0.7, area=2e-4, end="closed")],
])
def test_network_vs_fe(br):
    """Brute force: FE of the 1-D wave equation on the graph (linear elements,
    meshes 160/320 per metre, Richardson: error ~(kh)^4 ~ 1e-8 at 1.5 kHz;
    tol 2e-6), including multiplicities (FE repeats eigenvalues)."""
    fmax = 1500.0
    ref = cf.branched_network_frequencies(br, RHO, C0, fmax)
    fe = _richardson(_network_fe(br, C0, 160), _network_fe(br, C0, 320))
    fe = fe[fe > 1.0]   # the pressure FE has a spurious P = const, omega = 0 mode
    #                     when all ends are closed (no mass constraint); not a mode
    assert len(ref) >= 4
    assert np.allclose(fe[:len(ref)], ref, rtol=2e-6)
    assert fe[len(ref)] > fmax * (1 - 1e-6)


def test_network_near_coincident_poles():
    """Lengths 0.1*3 (float) and 0.3 differ by 5.6e-17: their poles are merged
    (pole_rtol 1e-12) and the junction-node mode sits between them; FE
    (Richardson 200/400 per metre, tol 2e-6) agrees, count included."""
    br = [dict(length=0.1, area=1e-4, end="closed"), dict(length=0.3, area=2e-4, end="closed"),
          dict(length=0.1 * 3, area=1e-4, end="open")]
    ref = cf.branched_network_frequencies(br, RHO, C0, 3000.0)
    fe = _richardson(_network_fe(br, C0, 200), _network_fe(br, C0, 400))
    fe = fe[fe > 1.0]
    assert np.allclose(fe[:len(ref)], ref, rtol=2e-6)
    assert fe[len(ref)] > 3000.0


def test_network_rho_cancels_and_branch_speed():
    """rho_f cancels; per-branch speed c: a single-speed branch with c given
    equals the common-speed result."""
    br = [dict(length=0.37, area=1e-4, end="closed"), dict(length=0.81, area=2e-4, end="open")]
    a = cf.branched_network_frequencies(br, 870.0, C0, 2000.0)
    b = cf.branched_network_frequencies(br, 1000.0, C0, 2000.0)
    c = cf.branched_network_frequencies([dict(x, c=C0) for x in br], 1000.0, 1.0, 2000.0)
    assert np.allclose(a, b, rtol=1e-14) and np.allclose(a, c, rtol=1e-14)


# ---------------------------------------------------------------------------
# 9. torsion
# ---------------------------------------------------------------------------

def test_torsion():
    """docs/theory.md#closed-form-limits formula and the 2x2 field matrix of sec. 3.2: fixed-fixed
    needs T[0,1] = 0 (theta(L) from Mz(0)), sign change across each f_n."""
    L, G, rt = 1.7, 80e9, 7850.0
    f = cf.torsion_fixed_fixed_frequencies(L, G, rt, 4)
    assert np.allclose(f, np.arange(1, 5) / (2 * L) * math.sqrt(G / rt), rtol=1e-15)
    J = 2e-8

    def t01(fq):
        w2 = (2 * math.pi * fq) ** 2
        return sla.expm(np.array([[0, 1 / (G * J)], [-w2 * rt * J, 0]]) * L)[0, 1]
    for fn in f:
        assert t01(fn * (1 - 1e-7)) * t01(fn * (1 + 1e-7)) < 0


# ---------------------------------------------------------------------------
# 10. cantilever with tip mass
# ---------------------------------------------------------------------------

def _beam_fe(L, EI, m, M_tip, n):
    """Hermite cubic Euler-Bernoulli elements, clamped at 0, point mass at L."""
    h = L / n
    k = EI / h ** 3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                                [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    me = m * h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                 [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    N = 2 * (n + 1)
    K = np.zeros((N, N)); M = np.zeros((N, N))
    for i in range(n):
        s = slice(2 * i, 2 * i + 4)
        K[s, s] += k; M[s, s] += me
    M[-2, -2] += M_tip
    K, M = K[2:, 2:], M[2:, 2:]
    return _lowest_freqs(K, M)


def test_tip_mass_zero_is_clamped_free():
    """M = 0: clamped-free beta L (Thomson App. D, docs/theory.md#references), exact to 30 digits."""
    L, EI, m = 1.3, 540.0, 0.71
    f = cf.cantilever_tip_mass_frequencies(L, EI, m, 0.0, 3000.0)
    ref = cf.euler_frequencies(cf.euler_beta_L("clamped-free", len(f)), L, EI, m)
    assert np.allclose(f, ref, rtol=1e-13)


def test_tip_mass_blevins_and_fe():
    """M/(mL) = 1: beta_1 L = 1.2479 (Blevins Tab. 8-8, 4 decimals); all modes
    up to 1.5 kHz against Hermite FE (h^4 convergence; Richardson
    (16 f_fine - f_coarse)/15 on 40/80 elements: discretisation error < 1e-8,
    but eigh on these stiffness matrices (EI/h^3 vs m h) loses ~1e-8 of the
    lowest mode; tol 1e-7).  M/(mL) = 5 likewise."""
    L, EI, m = 1.3, 540.0, 0.71
    for ratio in (1.0, 5.0):
        f = cf.cantilever_tip_mass_frequencies(L, EI, m, ratio * m * L, 1500.0)
        if ratio == 1.0:
            b1 = (2 * math.pi * f[0]) ** 0.5 * (m / EI) ** 0.25 * L
            assert abs(b1 - 1.2479) < 5e-5
        fc = _beam_fe(L, EI, m, ratio * m * L, 40)
        ff = _beam_fe(L, EI, m, ratio * m * L, 80)
        fe = (16 * ff[:len(f) + 1] - fc[:len(f) + 1]) / 15
        assert np.allclose(fe[:len(f)], f, rtol=1e-7)
        assert fe[len(f)] > 1500.0


def test_tip_mass_heavy_rayleigh():
    """Heavy tip mass: omega^2 -> 3EI/((M + 33/140 m L) L^3) (Rayleigh, static
    shape). Rayleigh is an upper bound with error O((mL/M)^2): M/mL = 1000 ->
    < 1e-6."""
    L, EI, m = 1.0, 100.0, 1.0
    M = 1000.0
    f1 = cf.cantilever_tip_mass_frequencies(L, EI, m, M, 1.0)[0]
    fr = math.sqrt(3 * EI / ((M + 33.0 / 140.0 * m * L) * L ** 3)) / (2 * math.pi)
    assert f1 <= fr and (fr - f1) / fr < 1e-6


# ---------------------------------------------------------------------------
# 11. orifice between two columns
# ---------------------------------------------------------------------------

Z0 = RHO * C0 / AF


def test_orifice_R0_is_column():
    """R = 0, L_o = 0: closed-closed column of L1 + L2 (all roots real), and
    open-closed -> quarter-wave column."""
    f = cf.orifice_between_columns_frequencies(0.4, 0.7, AF, C0, RHO, 0.0, 2000.0)
    ref = cf.liquid_column_frequencies(1.1, C0, ("closed", "closed"), 2000.0)
    assert np.allclose(f.real, ref, rtol=1e-12) and np.all(f.imag == 0)
    g = cf.orifice_between_columns_frequencies(0.4, 0.7, AF, C0, RHO, 0.0, 2000.0,
                                               ends=("open", "closed"))
    assert np.allclose(g.real, cf.liquid_column_frequencies(1.1, C0, ("open", "closed"), 2000.0),
                       rtol=1e-12)
    assert np.allclose(g.imag, 0, atol=1e-9)


@pytest.mark.parametrize("ratio", [0.5, 1.2, 4.0])
def test_orifice_symmetric_exact(ratio):
    """L1 = L2 = l, closed-closed, L_o = 0: F = sin x (2 j Z0 cos x - R sin x),
    x = k l. Roots: x = n pi (no flow through the orifice, undamped) and
    tan x = 2 j Z0/R:  R < 2 Z0: x = pi/2 + n pi + j atanh(R/(2 Z0));
    R > 2 Z0: x = n pi + j atanh(2 Z0/R) (n = 0: overdamped, purely
    imaginary). 30-digit oracle vs double-precision closed form: 1e-10."""
    l, fmax = 0.5, 2600.0
    R = ratio * Z0
    f = cf.orifice_between_columns_frequencies(l, l, AF, C0, RHO, R, fmax)
    s = C0 / l / (2 * math.pi)
    ref = [complex(n * math.pi, 0) * s for n in range(1, 10)]
    if R < 2 * Z0:
        ref += [complex(math.pi / 2 + n * math.pi, math.atanh(R / (2 * Z0))) * s for n in range(10)]
    else:
        ref += [complex(n * math.pi, math.atanh(2 * Z0 / R)) * s for n in range(10)]
    ref = sorted([z for z in ref if z.real <= fmax], key=lambda z: (z.real, z.imag))
    assert len(f) == len(ref)
    assert np.allclose(f, ref, rtol=1e-10, atol=1e-9)
    assert np.all(f.imag >= 0)  # passive: decaying or undamped


def _orifice_fe(L1, L2, R, Lo, ends, n_per_m):
    """Quadratic eigenproblem of a pressure FE with the orifice flow Q as an
    extra unknown (weak form of (A/rho) P'' + w^2 A/(rho c^2) P = 0, boundary
    term -j w Q at the end of column 1, +j w Q at the start of column 2):
        (K - w^2 M) P + j w Q (e1 - e2) = 0,   (e1 - e2).P - (R + j w Lo) Q = 0.
    Non-dimensional for conditioning: w = s c/(1 m), Q = q Af/(rho c), first
    block row divided by Af/rho. Companion linearisation, finite eigenvalues.
    Returns f = w/2pi [Hz]."""
    n1, n2 = int(round(n_per_m * L1)), int(round(n_per_m * L2))
    K1, M1 = _bar(n1, L1, 1.0, 1.0)      # (A/rho) and A/(rho c^2) * c^2 factored out
    K2, M2 = _bar(n2, L2, 1.0, 1.0)
    nP = n1 + n2 + 2
    K = sla.block_diag(K1, K2); M = sla.block_diag(M1, M2)   # K - s^2 M (per A/rho)
    b = np.zeros(nP); b[n1] = 1.0; b[n1 + 1] = -1.0
    keep = list(range(nP))
    if ends[0] == "open":
        keep.remove(0)
    if ends[1] == "open":
        keep.remove(nP - 1)
    K = K[np.ix_(keep, keep)]; M = M[np.ix_(keep, keep)]; b = b[keep]
    r = R / Z0                            # R Q = (R/Z0) q Af/(rho c) * Z0 ...
    lo = Lo * C0 / Z0                     # j w Lo Q = j s (Lo c/Z0) * (Z0 q Af/(rho c))
    # eq1 / (A/rho):  (K - s^2 M) P + j s q b = 0          [w Q rho/A = s q]
    # eq2 / Z0 ... :  b.P - (r + j s lo) q = 0             [Z0 Af/(rho c) = 1]
    n = len(keep) + 1
    A0 = np.zeros((n, n), complex); A1 = np.zeros((n, n), complex); A2 = np.zeros((n, n), complex)
    A0[:-1, :-1] = K; A0[-1, :-1] = b; A0[-1, -1] = -r
    A1[:-1, -1] = 1j * b; A1[-1, -1] = -1j * lo
    A2[:-1, :-1] = -M
    # (A0 + s A1 + s^2 A2) x = 0  ->  [[0, I], [-A0, -A1]] y = s [[I, 0], [0, A2]] y
    I = np.eye(n)
    AA = np.block([[np.zeros((n, n)), I], [-A0, -A1]])
    BB = np.block([[I, np.zeros((n, n))], [np.zeros((n, n)), A2]])
    sv = sla.eigvals(AA, BB)
    sv = sv[np.isfinite(sv) & (np.abs(sv) < 1e6)]
    return sv * C0 / (2 * math.pi)


def test_orifice_vs_fe_asymmetric_with_inertance():
    """Asymmetric columns, R = 0.7 Z0, L_o with omega L_o = Z0 at 500 Hz:
    complex roots against the FE quadratic eigenproblem (Richardson on
    30/60 elements per metre: measured error 2e-7 at 0.8 kHz, tol 2e-6
    relative in |f|; meshes kept small so the dense complex eig stays on the
    fast single-threaded LAPACK path); also the count in the band."""
    L1, L2, R = 0.4, 0.7, 0.7 * Z0
    Lo = Z0 / (2 * math.pi * 500.0)
    fmax = 1200.0
    f = cf.orifice_between_columns_frequencies(L1, L2, AF, C0, RHO, R, fmax, L_o=Lo)

    def pick(w):
        w = w[(w.real > -1e-6) & (w.real < fmax * 1.3) & (np.abs(w) > 1e-3)]
        return np.array(sorted(w, key=lambda z: z.real))
    fc = pick(_orifice_fe(L1, L2, R, Lo, ("closed", "closed"), 30))
    ff = pick(_orifice_fe(L1, L2, R, Lo, ("closed", "closed"), 60))
    fr = []
    for z in ff:  # Richardson, pairing by nearest coarse root
        zc = fc[np.argmin(np.abs(fc - z))]
        fr.append((4 * z - zc) / 3)
    fr = np.array(fr)
    fr_band = fr[fr.real <= fmax]
    assert len(fr_band) == len(f) >= 2
    assert np.allclose(fr_band, f, rtol=2e-6)
    assert np.all(f.imag > 0)


def test_orifice_open_open_slug_mode():
    """open-open with R > 0: the rigid slug becomes an overdamped mode,
    omega ~ j R Af/(rho (L1+L2)) corrected by compressibility; compare with
    the FE quadratic eigenproblem (Richardson 30/60; tol 1e-6 relative)."""
    L1, L2, R = 0.4, 0.7, 0.3 * Z0
    f = cf.orifice_between_columns_frequencies(L1, L2, AF, C0, RHO, R, 1000.0, ends=("open", "open"))
    assert f[0].real == 0.0 and f[0].imag > 0
    slug = R * AF / (RHO * (L1 + L2)) / (2 * math.pi)
    assert abs(f[0].imag - slug) / slug < 0.05

    def near(w, z):
        return w[np.argmin(np.abs(w - z))]
    wc = near(_orifice_fe(L1, L2, R, 0.0, ("open", "open"), 30), f[0])
    wf = near(_orifice_fe(L1, L2, R, 0.0, ("open", "open"), 60), f[0])
    assert abs((4 * wf - wc) / 3 - f[0]) / abs(f[0]) < 1e-6
