"""The reference functions themselves, against published numbers and limit cases.

The references of pipefsi.verify.references and tests/oracles/moc.py
transcribe the same field equations as the solver, so agreeing with the
solver cannot reveal an error in the equations; here each is checked
against something it does not share: published eigenvalues of beam theory
(Blevins, Formulas for Natural Frequency and Mode Shape, Table 8-1), the
Euler-Bernoulli limit, the classical decoupled limits (Korteweg's speed,
quarter-wave column, Joukowsky's pressure rise) and identities every
transfer matrix must satisfy.
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest

from oracles.closed_forms import timoshenko_ss_frequencies
from oracles.moc import AxialPipe, WaveFrontSolution
from pipefsi.verify import references as ref

# Blevins, Table 8-1 (single-span beams), lambda_i = beta_i L to 9 digits
BLEVINS = {("clamped", "clamped"): (4.73004074, 7.85320462, 10.9956078),
           ("clamped", "free"): (1.87510407, 4.69409113, 7.85475744),
           ("clamped", "pinned"): (3.92660231, 7.06858275, 10.2101761),
           ("pinned", "pinned"): (math.pi, 2 * math.pi, 3 * math.pi)}


@pytest.mark.parametrize("ends", list(BLEVINS))
def test_lateral_characteristic_euler_limit_equals_blevins(ends):
    """Shear stiffness 1e30 and no rotary inertia turn the Timoshenko
    determinant into Euler-Bernoulli's: its roots are
    ``f_i = lambda_i^2 / (2 pi L^2) sqrt(EI / m)`` with Blevins' lambda_i.
    rtol 3e-8: the table's 9 digits (half a unit of the last, squared)."""
    p = dict(EI=1.7e3, kGA=1e30, m=0.71, r=0.0)
    L = 1.3
    lam = np.array(BLEVINS[ends])
    f_ref = lam ** 2 / (2 * math.pi * L ** 2) * math.sqrt(p["EI"] / p["m"])
    roots = ref.scan_roots(lambda f, lib: ref.lateral_characteristic(f, p, L, *ends, lib=lib),
                           1.05 * f_ref[-1], n_scan=4000)
    assert roots.size == 3
    np.testing.assert_allclose(roots, f_ref, rtol=3e-8)


def test_lateral_characteristic_pinned_equals_timoshenko_closed_form():
    """With shear and rotary inertia, pinned-pinned: the determinant's roots
    equal the closed-form Timoshenko frequencies (another formulation: the
    frequency equation of a sine mode).  rtol 1e-10 (both exact)."""
    Ri, Ro, E, nu, rho_t, rho_f = 0.03, 0.036, 2.1e11, 0.3, 7850.0, 1000.0
    At, Af = math.pi * (Ro ** 2 - Ri ** 2), math.pi * Ri ** 2
    It, If = math.pi * (Ro ** 4 - Ri ** 4) / 4, math.pi * Ri ** 4 / 4
    G, kappa = E / (2 * (1 + nu)), 0.53
    m, r = rho_t * At + rho_f * Af, rho_t * It + rho_f * If
    L = 0.9                                 # stocky: shear lowers f_3 by ~10 %
    ss = timoshenko_ss_frequencies(L, 4, E, G, kappa, It, At, m, r)
    p = dict(EI=E * It, kGA=kappa * G * At, m=m, r=r)
    roots = ref.scan_roots(lambda f, lib: ref.lateral_characteristic(f, p, L, "pinned", "pinned",
                                                                     lib=lib),
                           0.5 * (ss[2] + ss[3]), n_scan=4000)
    np.testing.assert_allclose(roots, ss[:3], rtol=1e-10)
    # and the shear really matters here: well below Euler
    euler = (np.arange(1, 4) * math.pi) ** 2 / (2 * math.pi * L ** 2) * math.sqrt(E * It / m)
    assert np.all(roots < euler * 0.99)


def test_scan_roots_finds_every_simple_root():
    """``sin(pi f / 37)`` has simple roots at 37 n: all found, polished to 30
    digits (rtol 1e-14: float64 of the polished roots)."""
    def char(f, lib):
        return mp.sin(mp.pi * f / 37) if lib == "mp" else np.sin(np.pi * np.asarray(f) / 37)
    roots = ref.scan_roots(char, 500.0, n_scan=2000)
    np.testing.assert_allclose(roots, 37.0 * np.arange(1, 14), rtol=1e-14)


def test_delft_references_decoupled_limit():
    """nu = 0 in the Delft data (both ends anchored): the axial block falls
    apart into a liquid column open at the reservoir and closed at the valve,
    ``(2n - 1) c_K / 4L`` with Korteweg's speed ``c_K = (rho_f (1/K +
    2R/(E e)))^-1/2``, and a wall bar fixed at both ends, ``n c_s / 2L``,
    ``c_s = sqrt(E / rho_t)``.  The published Korteweg speed of the Delft
    pipe is 1025.7 m/s (Tijsseling 1996).  rtol 1e-10 (exact roots)."""
    d = dict(ref.DELFT_A, nu=0.0)
    cK = 1 / math.sqrt(d["rho_f"] * (1 / d["K"] + 2 * d["Ri"] / (d["E"] * d["e"])))
    assert round(cK, 1) == 1025.7
    cs = math.sqrt(d["E"] / d["rho_t"])
    f_max = 150.0
    n = np.arange(1, 50)
    expect = np.sort(np.r_[(2 * n - 1) * cK / (4 * d["L"]), n * cs / (2 * d["L"])])
    expect = expect[expect < f_max]
    got = ref.delft_problem_a_frequencies("anchored", "thin", f_max, data=d)
    assert got.size == expect.size == 7
    np.testing.assert_allclose(got, expect, rtol=1e-10)


@pytest.mark.parametrize("wall", ["thin", "thick"])
def test_axial_transfer_matrix_limits_and_identities(wall):
    """nu = 0: the 4x4 field matrix of (uz, w, N, P) is two decoupled bars,
    ``w = cos(kz)``, ``P = Ke k sin(kz) w0`` etc. with ``k = omega/c``; for
    nu = 0.3, ``det T = 1`` (trace A = 0) and ``T(z1 + z2) = T(z1) T(z2)``,
    and the float64 eigen-decomposition equals the 30-digit expm.
    rtol 1e-9: float64 eigen-decomposition of a 4x4 with kz ~ 10."""
    f, z = 47.0, 13.0
    w = 2 * math.pi * f
    d0 = dict(ref.DELFT_A, nu=0.0)
    T, c = ref.axial_transfer_matrix(f, z, wall, "np", d0)
    Ke = 1 / c["inv_Ke"]
    k, ks = w * math.sqrt(c["rho_f"] / Ke), w * math.sqrt(c["rho_t"] / c["E"])
    EA = c["E"] * c["At"]
    expect = np.array([[math.cos(ks * z), 0, math.sin(ks * z) / (EA * ks), 0],
                       [0, math.cos(k * z), 0, -math.sin(k * z) / (Ke * k)],
                       [-EA * ks * math.sin(ks * z), 0, math.cos(ks * z), 0],
                       [0, Ke * k * math.sin(k * z), 0, math.cos(k * z)]])
    for i in range(4):
        np.testing.assert_allclose(T[i], expect[i], rtol=1e-9,
                                   atol=1e-9 * np.abs(expect[i]).max())
    T1, _ = ref.axial_transfer_matrix(f, z, wall, "np")
    assert np.linalg.det(T1) == pytest.approx(1.0, rel=1e-9)
    Ta, _ = ref.axial_transfer_matrix(f, 5.0, wall, "np")
    Tb, _ = ref.axial_transfer_matrix(f, 8.0, wall, "np")
    # rows differ in units (m, m, N, Pa): compare each row to its own size
    for i in range(4):
        np.testing.assert_allclose((Ta @ Tb)[i], T1[i], rtol=1e-9, atol=1e-9 * np.abs(T1[i]).max())
    with mp.workdps(30):
        Tm, _ = ref.axial_transfer_matrix(mp.mpf(f), z, wall, "mp")
        Tm = np.array(Tm.tolist(), dtype=float)
    for i in range(4):
        np.testing.assert_allclose(T1[i], Tm[i], rtol=1e-9, atol=1e-9 * np.abs(Tm[i]).max())


def test_moc_oracle_is_joukowsky_without_poisson_coupling():
    """tests/oracles/moc.py with nu = 0 and an anchored valve: classical water
    hammer.  At the valve the pressure rises by Joukowsky's ``rho_f c V0``
    (c Korteweg's speed) for 0 < t < 2L/c, is ``-rho_f c V0`` for
    2L/c < t < 4L/c, and the wall does not move (rtol 1e-12)."""
    pipe = AxialPipe(L=20.0, R=0.3985, e=0.008, E=210e9, nu=0.0, rho_t=7900.0, K=2.1e9,
                     rho_f=1000.0)
    c = 1 / math.sqrt(pipe.rho_f * pipe.inv_Ke)
    V0 = 1.0
    sol = WaveFrontSolution(pipe, "anchored", V0, t_max=4.5 * pipe.L / c)
    T = 2 * pipe.L / c
    t = np.array([0.1, 0.5, 0.9, 1.1, 1.5, 1.9]) * T
    y = sol.state(pipe.L, t)
    jouk = pipe.rho_f * c * V0
    np.testing.assert_allclose(y[:, 1], [jouk] * 3 + [-jouk] * 3, rtol=1e-12)
    np.testing.assert_allclose(y[:, 2], 0.0, atol=1e-12)
    assert sol.c[0] == pytest.approx(c, rel=1e-12)
