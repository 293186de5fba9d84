"""Tests of the finite-element oracle :mod:`fe_frame` against closed forms.

Every expected value here is computed from a closed form written out in the
test itself (docs/theory.md#closed-form-limits and its references), never from the oracle's own
section code, so that the oracle is checked and not merely re-run.

Tolerances
----------
After Richardson extrapolation (meshes ``n_sub`` and ``2 n_sub``) the error
is ``O(h^4)`` and deterministic.  For axial and liquid waves it is known in
closed form: linear elements with consistent mass have the dispersion
``omega_h^2 = (6 c^2/h^2)(1 - cos kh)/(2 + cos kh)``, i.e.
``f_h/f = 1 + (kh)^2/24 + (kh)^4/1920 + ...``, so the extrapolated
frequency is low by ``(kh)^4/7680`` (``h`` the coarse mesh size).  The
measured errors match this law (e.g. 1.22e-6 predicted 1.27e-6 for the 4th
closed-closed column mode, ``n_sub = 40``).  Bending modes (reduced-
integration Timoshenko elements) have a larger constant, measured about
``(kh)^4/650``.  Each tolerance below is 2.5 to 12 times the predicted or
measured error of that case, and is far below the physical effect the test
is about (Poisson coupling, shear deformation, junction coupling: 1e-4 to
1e-1).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

from .fe_frame import (
    cowper_shear_coefficient,
    extrapolate,
    natural_frequencies,
    richardson_frequencies,
    richardson_modes,
    solve_modes,
)

# Seed pipe and oil (docs/theory.md#closed-form-limits, docs/theory.md#closed-form-limits).
STEEL = {"E": 2.07e11, "nu": 0.3, "rho_t": 7850.0}
OIL = {"rho_f": 870.0, "K": 1.4e9}
SEED_PIPE = {"Ri": 8.25e-3, "Ro": 8.25e-3 + 1.2e-3}


def pipe(a: str, b: str, **props) -> dict:
    """Return an element dict from node ``a`` to node ``b``."""
    return {"from": a, "to": b, **props}


def lame_Ke(K: float, E: float, nu: float, Ri: float, Ro: float) -> float:
    """Effective bulk modulus of the thick-wall (Lame) model, docs/theory.md#field-equations."""
    return 1.0 / (1.0 / K + (2.0 / E) * ((Ro**2 + Ri**2) / (Ro**2 - Ri**2) + nu))


def roots_between_poles(g, poles, w_max):
    """Return the roots of ``g`` on ``(0, w_max]`` between consecutive poles.

    ``g`` must increase monotonically from -inf to +inf between poles (true
    of admittance sums), so each interval holds exactly one root.
    """
    edges = np.unique(np.concatenate([[0.0], [p for p in poles if p < w_max], [w_max]]))
    roots = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        d = 1e-9 * (hi - lo)
        a, b = lo + d, hi - d
        if g(a) < 0 < g(b):
            roots.append(scipy.optimize.brentq(g, a, b, xtol=1e-14, rtol=1e-15))
    return np.array(roots)


def roots_by_scan(g, w_max, n=200_001):
    """Return the sign changes of a smooth ``g`` on ``(0, w_max)``, refined."""
    w = np.linspace(w_max * 1e-6, w_max, n)
    v = g(w)
    idx = np.flatnonzero(np.sign(v[:-1]) != np.sign(v[1:]))
    return np.array([scipy.optimize.brentq(g, w[i], w[i + 1], xtol=1e-14, rtol=1e-15)
                     for i in idx])


# --------------------------------------------------------------------------
# Liquid column
# --------------------------------------------------------------------------

# A nearly rigid pipe (E = 1000 x steel) with nu = 0: the liquid column then
# sees only the wall's hoop compliance in Ke and no Poisson coupling; all
# structural modes are above 3 kHz, so every mode below is a liquid mode.
RIGID = {"E": 2.07e14, "nu": 0.0, "rho_t": 7850.0}


def _column(fluid_a: str, length: float) -> dict:
    return {
        "nodes": {
            "A": {"position": (0.0, 0.0, 0.0), "fixed": "all", "fluid": fluid_a},
            "B": {"position": (0.0, 0.0, length), "fixed": "all", "fluid": "closed"},
        },
        "elements": [pipe("A", "B", **SEED_PIPE, **RIGID, **OIL)],
    }


@pytest.mark.parametrize("fluid_a", ["closed", "open"])
def test_liquid_column(fluid_a):
    """Liquid column in a nearly rigid, nu = 0 pipe (docs/theory.md#closed-form-limits).

    closed-closed: ``f_n = n c / (2 L)``; open-closed: ``(2n - 1) c / (4 L)``,
    with ``c = sqrt(Ke / rho_f)`` and Ke of the Lame formula (nu = 0).
    Measured error (n_sub = 40, 4 or 5 modes to 3 kHz): <= 1.3e-6 (closed)
    and 1.9e-6 (open, 5th mode); tolerance 5e-6.
    """
    L = 1.0
    c = np.sqrt(lame_Ke(OIL["K"], RIGID["E"], 0.0, **SEED_PIPE) / OIL["rho_f"])
    modes = richardson_modes(_column(fluid_a, L), 40, f_max=3000.0)
    assert np.all(modes.kinetic_fraction(["w"]) > 0.999)
    f = modes.frequencies
    n = np.arange(1, f.size + 1)
    expected = n * c / (2 * L) if fluid_a == "closed" else (2 * n - 1) * c / (4 * L)
    assert f.size == np.count_nonzero(expected <= 3000.0) == (4 if fluid_a == "closed" else 5)
    np.testing.assert_allclose(f, expected, rtol=5e-6)


def test_liquid_column_through_fixed_elbow():
    """Closed-closed column round an anchored sharp elbow (L = L1 + L2).

    With the elbow node fixed and nu = 0 the volume constraint at the elbow
    reduces to ``w1 = w2``: one column of length L1 + L2, ``f_n = n c/(2L)``,
    here with a given wave speed c (sets Ke = rho_f c^2).  Structural modes
    of the steel L are in the band but decoupled (nu = 0, anchored joints):
    liquid modes are picked by their kinetic energy.  Measured error with
    n_sub = 40: <= 2.7e-8 on 3 modes (error law: 5e-8); tolerance 3e-7.
    """
    c = 1250.0
    section = {**SEED_PIPE, "E": 2.07e11, "nu": 0.0, "rho_t": 7850.0, **OIL, "wave_speed": c}
    model = {
        "nodes": {
            "A": {"position": (0.0, 0.0, 0.0), "fixed": "all"},
            "B": {"position": (0.6, 0.0, 0.0), "fixed": "all"},
            "C": {"position": (0.6, 0.4, 0.0), "fixed": "all"},
        },
        "elements": [pipe("A", "B", **section), pipe("B", "C", **section)],
    }
    modes = richardson_modes(model, 40, f_max=1900.0)
    liquid = modes.kinetic_fraction(["w"])
    assert np.all((liquid > 0.999) | (liquid < 1e-6))  # exactly decoupled
    f = modes.frequencies[liquid > 0.999]
    np.testing.assert_allclose(f, np.arange(1, 4) * c / 2.0, rtol=3e-7)


# --------------------------------------------------------------------------
# Torsion, bending
# --------------------------------------------------------------------------


def test_torsion_fixed_fixed_oblique():
    """Torsion of a fixed-fixed pipe on an oblique axis (docs/theory.md#closed-form-limits).

    ``f_n = (n / 2L) sqrt(G / rho_t)`` (the liquid does not rotate).  The axis
    is oblique so that the global-local rotation is exercised; torsion modes
    are those whose kinetic energy is all rotational.  G is given explicitly.
    Measured error (n_sub = 30, 2 modes): 2.5e-7, as the error law predicts;
    tolerance 2e-6.
    """
    G = 8.1e10
    L = 1.3
    d = np.array([1.0, -2.0, 2.0]) / 3.0
    model = {
        "nodes": {
            "A": {"position": (0.1, 0.2, 0.3), "fixed": "all"},
            "B": {"position": tuple(np.array([0.1, 0.2, 0.3]) + L * d), "fixed": "all"},
        },
        "elements": [pipe("A", "B", **SEED_PIPE, **STEEL, G=G, **OIL)],
    }
    modes = richardson_modes(model, 30, f_max=2600.0)
    rot = modes.kinetic_fraction(["rx", "ry", "rz"])
    f = modes.frequencies[rot > 0.999]
    expected = np.arange(1, 3) / (2 * L) * np.sqrt(G / STEEL["rho_t"])
    np.testing.assert_allclose(f, expected, rtol=2e-6)


def _timoshenko_ss(k, m, r, EI, kGA):
    """Both roots f (Hz) of the Timoshenko simply supported equation."""
    # (kGA k^2 - w2 m)(EI k^2 + kGA - w2 r) = (kGA k)^2, a quadratic in w2.
    a = m * r
    b = -(kGA * k**2 * r + m * (EI * k**2 + kGA))
    c = kGA * k**2 * (EI * k**2 + kGA) - (kGA * k) ** 2
    w2 = np.roots([a, b, c])
    return np.sort(np.sqrt(w2.real)) / (2 * np.pi)


def test_timoshenko_simply_supported():
    """Stubby simply supported liquid-filled pipe (docs/theory.md#closed-form-limits).

    Pinned ends: ``ux = uy = uz = 0``; the bending rotations (``rx``, ``ry``
    for an axis along z) stay free, so the moment vanishes naturally; the
    rotation about the axis (``rz``) is fixed to remove the torsional rigid
    mode (it does not touch bending).  ``k = n pi / L``; each root twice.
    The pipe (Ro = 50 mm, L = 0.5 m) is stubby: shear and rotary inertia
    bring mode 4 down to 48 % of Euler-Bernoulli, which the test checks too
    (< 60 %).  Measured error (n_sub = 40, 8 modes to 8 kHz): 4.1e-6 (mode 4);
    tolerance 1.5e-5.
    """
    Ri, Ro, L = 0.04, 0.05, 0.5
    E, nu, rho_t = STEEL["E"], STEEL["nu"], STEEL["rho_t"]
    pinned = ["ux", "uy", "uz", "rz"]
    model = {
        "nodes": {
            "A": {"position": (0.0, 0.0, 0.0), "fixed": pinned},
            "B": {"position": (0.0, 0.0, L), "fixed": pinned},
        },
        "elements": [pipe("A", "B", Ri=Ri, Ro=Ro, **STEEL, **OIL)],
    }
    modes = richardson_modes(model, 40, f_max=8000.0)
    lateral = modes.kinetic_fraction(["ux", "uy", "rx", "ry"])
    f = modes.frequencies[lateral > 0.999]

    Af, At = np.pi * Ri**2, np.pi * (Ro**2 - Ri**2)
    It, If = np.pi * (Ro**4 - Ri**4) / 4, np.pi * Ri**4 / 4
    m = rho_t * At + OIL["rho_f"] * Af
    r = rho_t * It + OIL["rho_f"] * If
    kGA = cowper_shear_coefficient(Ri, Ro, nu) * E / (2 * (1 + nu)) * At
    expected = np.sort(np.concatenate(
        [_timoshenko_ss(n * np.pi / L, m, r, E * It, kGA) for n in range(1, 6)]))
    expected = np.repeat(expected[expected <= 8000.0], 2)
    assert f.size == expected.size == 8
    np.testing.assert_allclose(f, expected, rtol=1.5e-5)
    euler = (4 * np.pi / L) ** 2 * np.sqrt(E * It / m) / (2 * np.pi)
    assert f[-1] < 0.6 * euler


def test_cantilever_euler_bernoulli_limit():
    """Slender clamped-free pipe vs Euler-Bernoulli (Thomson App. D, docs/theory.md#references).

    ``f = (beta L)^2 / (2 pi L^2) sqrt(E It / m)``, ``cos(bL) cosh(bL) = -1``.
    Timoshenko differs from it by ``f_T / f_EB = 1 - a / L^2 + O(L^-4)``
    (shear and rotary inertia, ``a ~ rg^2 (beta L)^2``), about 5e-5 (mode 1)
    and 4e-4 (mode 2) for L = 3 m.  Solving L = 3 m and 6 m and eliminating
    the ``1/L^2`` term leaves ``O(L^-4)`` ~ 2e-7 plus the FE error
    (n_sub = 40, 3e-7); measured residual 3.8e-7, tolerance 2e-6.  FE must
    lie below EB, and Thomson's tabulated ``beta L = 1.8751, 4.6941`` must be
    reproduced to their 5 digits.
    """
    Ri, Ro = SEED_PIPE["Ri"], SEED_PIPE["Ro"]
    m = STEEL["rho_t"] * np.pi * (Ro**2 - Ri**2) + OIL["rho_f"] * np.pi * Ri**2
    EI = STEEL["E"] * np.pi * (Ro**4 - Ri**4) / 4
    beta_L = np.array([scipy.optimize.brentq(lambda x: np.cos(x) * np.cosh(x) + 1, a, b)
                       for a, b in ((1.5, 2.5), (4.0, 5.0))])
    np.testing.assert_allclose(beta_L, [1.8751, 4.6941], atol=5e-5)

    ratios = []
    for L in (3.0, 6.0):
        model = {
            "nodes": {
                "A": {"position": (0.0, 0.0, 0.0), "fixed": "all"},
                "B": {"position": (L, 0.0, 0.0), "fluid": "closed"},
            },
            "elements": [pipe("A", "B", **SEED_PIPE, **STEEL, **OIL)],
        }
        euler = np.repeat(beta_L**2, 2) / (2 * np.pi * L**2) * np.sqrt(EI / m)
        modes = richardson_modes(model, 40, f_max=1.01 * euler[-1])
        f = modes.frequencies[modes.kinetic_fraction(["uy", "uz", "ry", "rz"]) > 0.999]
        assert f.size == 4
        assert np.all(f < euler)
        ratios.append(f / euler)
    limit = (4 * ratios[1] - ratios[0]) / 3
    np.testing.assert_allclose(limit, 1.0, atol=2e-6)


# --------------------------------------------------------------------------
# Axial FSI: Skalak wave speeds, FDLL200, point mass and spring
# --------------------------------------------------------------------------


def _skalak(E, nu, rho_t, rho_f, K, R, e):
    """Skalak/Tijsseling thin-wall coupled wave speeds (docs/theory.md#closed-form-limits)."""
    K_star = 1 / (1 / K + 2 * R * (1 - nu**2) / (E * e))
    cf2, ct2 = K_star / rho_f, E / rho_t
    g2 = (cf2 + ct2 + 2 * nu**2 * (rho_f / rho_t) * (R / e) * cf2) / 2
    root = np.sqrt(g2**2 - cf2 * ct2)
    return np.sqrt(g2 - root), np.sqrt(g2 + root)


def _lame_speeds(E, nu, rho_t, rho_f, K, R, e):
    """Thick-wall wave speeds of the 4-equation model (docs/theory.md#field-equations).

    Plane waves of ``[uz'; w'] = C [N; q]`` with axial inertia
    ``diag(rho_t At, rho_f Af)`` travel at ``1/c^2`` = eigenvalues of
    ``C diag(rho_t At, rho_f Af)``.
    """
    Ri, Ro = R, R + e
    Af, At = np.pi * Ri**2, np.pi * (Ro**2 - Ri**2)
    alpha = 2 * nu * Af / (E * At)
    inv_Ke = 1 / K + (2 / E) * ((Ro**2 + Ri**2) / (Ro**2 - Ri**2) + nu)
    C = np.array([[1 / (E * At), alpha / Af], [alpha / Af, inv_Ke / Af]])
    slow2 = np.linalg.eigvals(C @ np.diag([rho_t * At, rho_f * Af]))
    return tuple(np.sort(1 / np.sqrt(slow2.real)))


# Seed pipe with oil, quoted speeds 1213.10 / 5156.06 m/s (docs/theory.md#closed-form-limits);
# Delft "Problem A" steel pipe with water, 1024.7 / 5280.5 m/s [LIT]
# (Delft Hydraulics Problem A, docs/theory.md#references).
_AXIAL_CASES = {
    "seed-thin": ({**STEEL, **OIL}, 8.25e-3, 1.2e-3, "thin", (1213.10, 5156.06), 0.006),
    "delft-thin": ({"E": 210e9, "nu": 0.3, "rho_t": 7900.0, "rho_f": 1000.0, "K": 2.1e9},
                   0.3985, 8e-3, "thin", (1024.7, 5280.5), 0.06),
    "seed-thick": ({**STEEL, **OIL}, 8.25e-3, 1.2e-3, "thick", None, None),
}


@pytest.mark.parametrize("case", list(_AXIAL_CASES))
def test_coupled_axial_wave_speeds(case):
    """Poisson-coupled axial wave speeds (docs/theory.md#field-equations and 8).

    Both ends anchored and closed: ``uz = w = 0`` there, so each family has
    exactly ``f_n = n c / (2 L)`` (L = 1 m).  Axial modes are those whose
    kinetic energy is in ``ux`` (axis along x) and ``w``; the liquid-
    dominated family is the slow one.  Thin wall: against the Skalak formula
    and the quoted speeds (to half a unit of their last digit plus margin).
    Thick wall (default): against the eigenvalues of the compliance-inertia
    product with the Lame coefficients (0.51 % and 0.03 % below thin for the
    seed pipe).  Measured error of c (n_sub = 80, modes F1-F6, S1-S2):
    <= 4e-7 (F6, as the error law predicts); tolerance 2e-6.
    """
    props, R, e, wall, quoted, atol = _AXIAL_CASES[case]
    L = 1.0
    model = {
        "nodes": {
            "A": {"position": (0.0, 0.0, 0.0), "fixed": "all"},
            "B": {"position": (L, 0.0, 0.0), "fixed": "all"},
        },
        "elements": [pipe("A", "B", Ri=R, Ro=R + e, **props, wall=wall)],
    }
    modes = richardson_modes(model, 80, f_max=5300.0)
    axial = modes.kinetic_fraction(["ux", "w"]) > 0.999
    liquid = modes.kinetic_fraction(["w"]) > 0.5
    f_fluid = modes.frequencies[axial & liquid][:6]
    f_wall = modes.frequencies[axial & ~liquid]
    assert f_fluid.size == 6 and f_wall.size == 2
    c_fluid = 2 * L * f_fluid / np.arange(1, 7)
    c_wall = 2 * L * f_wall / np.arange(1, 3)

    speeds = _skalak if wall == "thin" else _lame_speeds
    cF, cS = speeds(props["E"], props["nu"], props["rho_t"], props["rho_f"], props["K"], R, e)
    np.testing.assert_allclose(c_fluid, cF, rtol=2e-6)
    np.testing.assert_allclose(c_wall, cS, rtol=2e-6)
    if quoted is not None:
        np.testing.assert_allclose([c_fluid[0], c_wall[0]], quoted, atol=atol)


def test_fdll200_code_aster():
    """code_aster FDLL200, clamped/free closed pipe (docs/theory.md#references).

    L = 1 m, Ro = 0.1 m, Ri = 0.09 m, E = 1e10, rho_t = 1e4, nu = 0; liquid
    rho_f = 1000, wave speed 1000 m/s including wall compliance.  End A:
    wall clamped, liquid open (P = 0); end B: wall free, closed by a massless
    cap.  ``tan(kL) = +-r``, ``r = sqrt((At/Af) E/(rho_f c^2))``, k = w/c,
    first root 157.93981 Hz [SRC].  The cantilever's lateral and torsion
    modes are in the band too; axial ones are picked by their kinetic energy
    in ``uz`` and ``w``.  Measured error (n_sub = 30, 4 modes to 900 Hz):
    2.1e-8 on mode 1 (3.3e-6 Hz), <= 1.3e-7 overall; tolerance 1e-6, and
    1e-5 Hz against the quoted 157.93981 Hz (exact root 157.9398067 Hz:
    rounding 3.3e-6 Hz plus FE error).
    """
    Ri, Ro, L, c = 0.09, 0.1, 1.0, 1000.0
    model = {
        "nodes": {
            "A": {"position": (0.0, 0.0, 0.0), "fixed": "all", "fluid": "open"},
            "B": {"position": (0.0, 0.0, L), "fluid": "closed"},
        },
        "elements": [pipe("A", "B", Ri=Ri, Ro=Ro, E=1e10, nu=0.0, rho_t=1e4,
                          rho_f=1000.0, K=2.2e9, wave_speed=c)],
    }
    modes = richardson_modes(model, 30, f_max=900.0)
    axial = modes.kinetic_fraction(["uz", "w"]) > 0.999
    f = modes.frequencies[axial]

    r = np.sqrt((Ro**2 - Ri**2) / Ri**2 * 1e10 / (1000.0 * c**2))
    n = np.arange(0, 2)
    kL = np.sort(np.concatenate([np.arctan(r) + n * np.pi, np.pi - np.arctan(r) + n * np.pi]))
    expected = kL * c / (2 * np.pi * L)
    assert f.size == 4
    np.testing.assert_allclose(f, expected, rtol=1e-6)
    np.testing.assert_allclose(f[0], 157.93981, atol=1e-5)


def test_axial_tip_mass_and_spring():
    """Axial rod, clamped at A, point mass and axial spring at the free end B.

    nu = 0 and both liquid ends open, so the wall is uncoupled from the
    liquid: ``E At k cos(kL) = (w^2 Mc - Ks) sin(kL)``, ``k = w sqrt(rho_t/E)``.
    The open-open liquid column adds a zero-energy slug mode, which must be
    dropped, and modes ``n c / (2L)``.  Measured error (n_sub = 40): 1.4e-8
    on the 2 axial wall modes to 4 kHz, 1.2e-6 on the 4 liquid modes to
    2.5 kHz (error law: 1.27e-6); tolerance 5e-6.
    """
    L, Mc, Ks = 1.0, 0.3, 2.0e7
    Ri, Ro = SEED_PIPE["Ri"], SEED_PIPE["Ro"]
    section = {**SEED_PIPE, **STEEL, "nu": 0.0, **OIL}
    model = {
        "nodes": {
            "A": {"position": (0.0, 0.0, 0.0), "fixed": "all", "fluid": "open"},
            "B": {"position": (0.0, 0.0, L), "fluid": "open", "mass": Mc,
                  "springs": {"uz": Ks, "ux": 1e6, "uy": 1e6}},
        },
        "elements": [pipe("A", "B", **section)],
    }
    modes = richardson_modes(model, 40, f_max=4000.0)
    f_wall = modes.frequencies[modes.kinetic_fraction(["uz"]) > 0.999]
    f_liquid = modes.frequencies[modes.kinetic_fraction(["w"]) > 0.999]

    E, rho_t, At = STEEL["E"], STEEL["rho_t"], np.pi * (Ro**2 - Ri**2)

    def g(w):
        k = w * np.sqrt(rho_t / E)
        return E * At * k * np.cos(k * L) - (w**2 * Mc - Ks) * np.sin(k * L)

    expected = roots_by_scan(g, 2 * np.pi * 4000.0) / (2 * np.pi)
    assert expected.size == 2
    np.testing.assert_allclose(f_wall, expected, rtol=5e-6)
    c = np.sqrt(lame_Ke(OIL["K"], E, 0.0, Ri, Ro) / OIL["rho_f"])
    f_liquid = f_liquid[f_liquid < 2500.0]
    assert f_liquid.size == 4
    np.testing.assert_allclose(f_liquid, np.arange(1, 5) * c / (2 * L), rtol=5e-6)


# --------------------------------------------------------------------------
# Networks: tee and L-frame
# --------------------------------------------------------------------------


def test_tee_rigid_liquid_network():
    """Liquid in an anchored tee with three different branches.

    nu = 0, every node anchored: the liquid decouples from the steel and the
    branch admittances at the junction sum to zero (docs/theory.md#closed-form-limits):
    ``sum_closed (Af/(rho_f c)) tan(k l) - sum_open (Af/(rho_f c)) cot(k l) = 0``
    with each branch's own Af, c and ``k = w/c``.  One branch *ends* at the
    junction, two *start* there, so both signs of the volume constraint are
    used.  Measured error (n_sub = 30, 4 modes to 1.5 kHz): 6.6e-8;
    tolerance 5e-7.
    """
    rho_f = OIL["rho_f"]
    wall = {"E": 2.07e11, "nu": 0.0, "rho_t": 7850.0, "rho_f": rho_f, "K": OIL["K"]}
    branches = [  # (far node, position, Ri, wave speed, far end, junction is start?)
        ("A", (0.7, 0.0, 0.0), 8.25e-3, 1200.0, "closed", True),
        ("B", (0.0, 0.45, 0.0), 6.0e-3, 1300.0, "closed", False),
        ("C", (0.0, 0.0, 0.3), 10.0e-3, 1100.0, "open", True),
    ]
    nodes = {"J": {"position": (0.0, 0.0, 0.0), "fixed": "all"}}
    elements = []
    for name, pos, Ri, c, end, start in branches:
        nodes[name] = {"position": pos, "fixed": "all", "fluid": end}
        a, b = ("J", name) if start else (name, "J")
        elements.append(pipe(a, b, Ri=Ri, Ro=Ri + 1.5e-3, wave_speed=c, **wall))
    modes = richardson_modes({"nodes": nodes, "elements": elements}, 30, f_max=1500.0)
    liquid = modes.kinetic_fraction(["w"])
    assert np.all((liquid > 0.999) | (liquid < 1e-6))
    f = modes.frequencies[liquid > 0.999]

    def admittance_sum(w):
        total = 0.0
        for _, pos, Ri, c, end, _ in branches:
            kl = w / c * np.linalg.norm(pos)
            y = np.pi * Ri**2 / (rho_f * c)
            total += y * np.tan(kl) if end == "closed" else -y / np.tan(kl)
        return total

    poles = []
    for _, pos, _, c, end, _ in branches:
        offset = 0.5 if end == "closed" else 1.0
        poles += [(n + offset) * np.pi * c / np.linalg.norm(pos) for n in range(20)]
    expected = roots_between_poles(admittance_sum, poles, 2 * np.pi * 1500.0) / (2 * np.pi)
    assert f.size == expected.size == 4
    np.testing.assert_allclose(f, expected, rtol=5e-7)


def _l_frame(rotation: np.ndarray | None = None) -> dict:
    """Free-free L of the seed pipe (0.6 m + 0.4 m), closed ends, FSI on."""
    pts = {"A": (0.0, 0.0, 0.0), "B": (0.6, 0.0, 0.0), "C": (0.6, 0.4, 0.0)}
    if rotation is not None:
        pts = {k: tuple(rotation @ np.array(v)) for k, v in pts.items()}
    section = {**SEED_PIPE, **STEEL, **OIL}
    return {
        "nodes": {k: {"position": v} for k, v in pts.items()},
        "elements": [pipe("A", "B", **section), pipe("B", "C", **section)],
    }


def _tee_frame() -> dict:
    """Tee of the seed pipe, one anchored end, a mass and springs, FSI on."""
    section = {**SEED_PIPE, **STEEL, **OIL}
    return {
        "nodes": {
            "A": {"position": (0.0, 0.0, 0.0), "fixed": "all"},
            "J": {"position": (0.5, 0.0, 0.0), "mass": 0.2},
            "B": {"position": (0.9, 0.0, 0.0), "fluid": "open",
                  "springs": {"uy": 1e5, "uz": 1e5, "rx": 50.0}},
            "C": {"position": (0.5, 0.0, 0.35), "fluid": "closed"},
        },
        "elements": [pipe("A", "J", **section), pipe("J", "B", **section),
                     pipe("C", "J", **section)],
    }


@pytest.mark.parametrize("make, n_rigid", [(_l_frame, 6), (_tee_frame, 0)])
def test_frame_self_convergence(make, n_rigid):
    """L-frame (free-free) and tee: the oracle converges as designed.

    No closed form; checks that (i) raw meshes n_sub = 16, 32, 64 converge
    as h^2 (ratio of successive differences 4 within 3 %; measured within
    0.9 %), (ii) Richardson from (16, 32) and from (32, 64) agree to
    5e-5 (measured <= 1.7e-5: bending modes near 600 Hz have ``k h ~ 0.4``
    on the 16-mesh, whose ``O(h^4)`` error dominates), and (iii) the
    free-free L drops exactly its six rigid-body modes.
    """
    model = make()
    f_max = 600.0
    coarse, mid, fine = (solve_modes(model, n, f_max=1.3 * f_max) for n in (16, 32, 64))
    r1 = extrapolate(coarse, mid, f_max)
    r2 = extrapolate(mid, fine, f_max)
    n = r2.frequencies.size
    assert n >= 5
    assert r1.frequencies.size == n
    np.testing.assert_allclose(r1.frequencies, r2.frequencies, rtol=5e-5)
    # The public one-call form gives the same numbers (same arithmetic).
    np.testing.assert_allclose(richardson_frequencies(model, 16, f_max), r1.frequencies,
                               rtol=1e-12)
    f16, f32, f64 = (m.frequencies[:n] for m in (coarse, mid, fine))
    np.testing.assert_allclose((f16 - f32) / (f32 - f64), 4.0, rtol=0.03)

    f_all = natural_frequencies(model, 4)
    assert f_all[0] > 1.0  # no rigid-body mode left
    assert _reduced_size(model, 4) - f_all.size == n_rigid


def _reduced_size(model: dict, n_sub: int) -> int:
    """Dimension of the constrained FE space (all modes incl. rigid ones)."""
    from .fe_frame import _assemble, _reduction

    return _reduction(_assemble(model, n_sub)).size


def test_l_frame_rotation_invariance():
    """Rotating the whole model leaves the frequencies unchanged.

    The element matrices are isotropic about the element axis, so the
    discrete spectrum is invariant to round-off (measured 2.2e-15;
    tolerance 1e-11).  Checks the global-local transformation of all 14 DOFs.
    """
    angle = 0.7
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    W = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    Q = np.eye(3) + np.sin(angle) * W + (1 - np.cos(angle)) * W @ W
    f0 = natural_frequencies(_l_frame(), 12, n_modes=20)
    f1 = natural_frequencies(_l_frame(Q), 12, n_modes=20)
    np.testing.assert_allclose(f1, f0, rtol=1e-11)


@pytest.mark.parametrize("make", [_l_frame, _tee_frame])
def test_element_orientation_invariance(make):
    """Reversing an element's from/to leaves the spectrum unchanged.

    A reversed element flips ``e`` and swaps which end is "starting" and
    which "ending", so every sign of the volume constraint
    ``sum_ending Af (w - u.e) - sum_starting Af (w - u.e)`` at the free
    (moving) junctions and closed ends is exercised; the FE space is the
    same, so the frequencies agree to round-off (measured 1.2e-15; tolerance
    1e-11).
    """
    model = make()
    f0 = natural_frequencies(model, 8, n_modes=25)
    for i, el in enumerate(model["elements"]):
        flipped = [dict(e) for e in model["elements"]]
        flipped[i]["from"], flipped[i]["to"] = el["to"], el["from"]
        f1 = natural_frequencies({**model, "elements": flipped}, 8, n_modes=25)
        np.testing.assert_allclose(f1, f0, rtol=1e-11)


def test_input_errors():
    """Input checking: unknown node, bad DOF name, bad wall option, orphan node."""
    good = _l_frame()
    a_to_b, b_to_c = good["elements"]
    with pytest.raises(ValueError, match="unknown node"):
        natural_frequencies({**good, "elements": [a_to_b, {**b_to_c, "to": "X"}]}, 4)
    nodes = {**good["nodes"], "A": {"position": (0, 0, 0), "fixed": ["uq"]}}
    with pytest.raises(ValueError, match="unknown DOF"):
        natural_frequencies({**good, "nodes": nodes}, 4)
    with pytest.raises(ValueError, match="wall"):
        natural_frequencies({**good, "elements": [a_to_b, {**b_to_c, "wall": "x"}]}, 4)
    with pytest.raises(ValueError, match="belongs to no element"):
        natural_frequencies({**good, "elements": [a_to_b]}, 4)
