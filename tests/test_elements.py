"""Element level: closed-form field matrices against expm, identities, wave speeds."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

import pipefsi as pf
from pipefsi.elements.funcs import c0_dd, c1_dd
from pipefsi.elements.straight import BLOCKS, field_matrix, line_properties, system_matrix
from oracles.closed_forms import axial_4eq_wave_speeds, skalak_wave_speeds


def _sections(steel):
    rubber = pf.Material(1500.0, 1.5e9, 0.35, shear_modulus=3.5e9, hoop_modulus=0.8e9,
                         loss_factor=0.1, name="rubber")
    return {
        "thick": pf.Section(16.5e-3, steel, wall_thickness=1.2e-3),
        "thin": pf.Section(16.5e-3, steel, wall_thickness=1.2e-3, wall="thin"),
        "wave_speed": pf.Section(16.5e-3, steel, wall_thickness=1.2e-3, wave_speed=1100.0),
        "hose": pf.Section(12.7e-3, rubber, outer_diameter=20.8e-3),
        # FDLL200: wall and liquid wave speeds both 1000 m/s (coincident roots)
        "coincident": pf.Section(0.18, pf.Material(1e4, 1e10, 0.0), outer_diameter=0.2,
                                 wave_speed=1000.0),
    }


OMEGAS = 2 * np.pi * np.array([0.0, 1e-4, 0.5, 7.0, 60.0, 400.0, 1000.0, 2500.0,
                               300.0 + 40.0j, 1500.0 - 200.0j])


@pytest.mark.parametrize("kind", ["thick", "thin", "wave_speed", "hose", "coincident"])
@pytest.mark.parametrize("length", [0.01, 0.2, 1.0, 3.0])
def test_closed_form_equals_expm(kind, length, oil, steel):
    """T(l) = expm(A l) (docs/theory.md#field-equations): closed form vs scipy's Pade expm.

    Compared per decoupled block after a diagonal similarity that balances
    ``A`` (``scipy.linalg.matrix_balance``): entries of different units then
    have comparable size and a norm-wise error is meaningful even where some
    entries vanish (e.g. ``omega l / c = pi``).  Tolerance 1e-10: expm is
    accurate to ~1e-13 on balanced blocks of this size (entries below e^30).
    """
    sec = _sections(steel)[kind]
    fluid = pf.Fluid(1000.0, 2.2e9) if kind == "coincident" else oil
    p = line_properties(sec, fluid)
    A = system_matrix(p, OMEGAS)
    T = field_matrix(p, OMEGAS, length)
    for i in range(OMEGAS.size):
        for idx in BLOCKS.values():
            ix = np.ix_(idx, idx)
            Ab = A[i][ix]
            _, (sc, _) = sla.matrix_balance(Ab, permute=False, separate=True)
            D, Dinv = np.diag(sc), np.diag(1.0 / sc)
            E = Dinv @ sla.expm(Ab * length) @ D
            err = np.linalg.norm(Dinv @ T[i][ix] @ D - E) / np.linalg.norm(E)
            assert err < 1e-10, (kind, length, OMEGAS[i], idx, err)


def test_field_matrix_semigroup_and_identity(tube, oil):
    """T(0) = I, T(l1 + l2) = T(l2) T(l1), T(-l) = T(l)^-1 (exact identities of expm).

    Tolerance 1e-12 on O(1)-conditioned short pieces.
    """
    p = line_properties(tube, oil)
    w = OMEGAS
    assert np.allclose(field_matrix(p, w, 0.0), np.eye(14), rtol=0, atol=1e-15)
    for l1, l2 in [(0.1, 0.25), (0.3, 0.05)]:
        T12 = field_matrix(p, w, l1 + l2)
        prod = field_matrix(p, w, l2) @ field_matrix(p, w, l1)
        for i in range(w.size):
            bound = 1e-14 * (np.abs(field_matrix(p, w[i:i + 1], l2)[0])
                             @ np.abs(field_matrix(p, w[i:i + 1], l1)[0])).max()
            assert np.abs(T12[i] - prod[i]).max() < bound
    Tm, Tp = field_matrix(p, w, -0.2), field_matrix(p, w, 0.2)
    for i in range(w.size):
        # rounding of a product is bounded by eps |T(-l)| |T(l)| (entry-wise, in any units)
        bound = 1e-14 * (np.abs(Tm[i]) @ np.abs(Tp[i])).max()
        assert np.abs(Tm[i] @ Tp[i] - np.eye(14)).max() < bound


def test_divided_differences_match_high_precision():
    """c0[s1,s2], c1[s1,s2] against mpmath at 40 digits, near and at coincidence.

    These are the entire functions behind every field matrix (elements/funcs.py);
    tolerance 1e-13 relative (double precision with no cancellation).
    """
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 40
    l = 0.7
    cases = [(4.0, 4.0 * (1 + 1e-9)), (-30.0, -30.0), (25.0, -25.0), (1e-8, -1e-8), (0.0, 0.0),
             (3.0 + 2j, 3.0 + 2.000001j), (-400.0, -401.0), (200.0, 0.0), (-4.0, 1.0)]
    for s1, s2 in cases:
        def c0(s):
            return mp.cosh(mp.sqrt(s) * l)

        def c1(s):
            r = mp.sqrt(s)
            return mp.sinh(r * l) / r if s != 0 else mp.mpf(l)
        a, b = mp.mpc(s1), mp.mpc(s2)
        if a == b:
            ref0 = mp.diff(c0, a) if a != 0 else mp.mpf(l) ** 2 / 2
            ref1 = mp.diff(c1, a) if a != 0 else mp.mpf(l) ** 3 / 6
        else:
            ref0 = (c0(a) - c0(b)) / (a - b)
            ref1 = (c1(a) - c1(b)) / (a - b)
        got0 = complex(c0_dd(np.array([s1]), np.array([s2]), l)[0])
        got1 = complex(c1_dd(np.array([s1]), np.array([s2]), l)[0])
        assert abs(got0 - complex(ref0)) <= 1e-13 * abs(complex(ref0)), (s1, s2)
        assert abs(got1 - complex(ref1)) <= 1e-13 * abs(complex(ref1)), (s1, s2)


def _axial_speeds(sec, fluid):
    """Wave speeds from the eigenvalues of the axial block: lambda = +- j omega / c."""
    p = line_properties(sec, fluid)
    w = 2 * np.pi * 100.0
    A = system_matrix(p, np.array([w]))[0]
    idx = np.array(BLOCKS["axial"])
    lam = np.linalg.eigvals(A[np.ix_(idx, idx)])
    c = np.sort(w / np.abs(lam.imag))
    return c[0], c[2]


def test_axial_wave_speeds_skalak_seed_pipe(oil, steel):
    """Thin wall: 1213.10 and 5156.06 m/s (docs/theory.md#closed-form-limits, seed pipe).

    Quoted to 6 digits, so rtol 1e-6; the independent Skalak formula is matched
    to 1e-12.
    """
    sec = pf.Section(16.5e-3, steel, wall_thickness=1.2e-3, wall="thin")
    cf, cs = _axial_speeds(sec, oil)
    assert cf == pytest.approx(1213.10, rel=1e-6)
    assert cs == pytest.approx(5156.06, rel=1e-6)
    ref = skalak_wave_speeds(8.25e-3, 1.2e-3, 2.07e11, 0.3, 7850.0, 1.4e9, 870.0)
    assert cf == pytest.approx(ref[0], rel=1e-12)
    assert cs == pytest.approx(ref[1], rel=1e-12)


def test_axial_wave_speeds_delft_problem_a():
    """Delft Problem A, thin wall: 1024.7 and 5280.5 m/s [LIT] (Delft Hydraulics Problem A, docs/theory.md#references).

    Quoted to 5 digits: rtol 5e-5.  Thick wall (Lame) vs the independent
    4-equation oracle to 1e-12.
    """
    fl = pf.Fluid(1000.0, 2.1e9)
    mat = pf.Material(7900.0, 2.1e11, 0.3)
    thin = pf.Section(0.797, mat, wall_thickness=0.008, wall="thin")
    cf, cs = _axial_speeds(thin, fl)
    assert cf == pytest.approx(1024.7, rel=5e-5)
    assert cs == pytest.approx(5280.5, rel=5e-5)
    thick = pf.Section(0.797, mat, wall_thickness=0.008)
    ref = axial_4eq_wave_speeds(0.3985, 0.4065, 2.1e11, 0.3, 7900.0, 2.1e9, 1000.0, wall="thick")
    got = _axial_speeds(thick, fl)
    assert got[0] == pytest.approx(ref[0], rel=1e-12)
    assert got[1] == pytest.approx(ref[1], rel=1e-12)


def test_poisson_zero_decouples(steel, oil):
    """nu -> 0: the axial block splits into wall (c = sqrt(E/rho_t)) and liquid
    (c = sqrt(Ke/rho_f)) waves with no coupling terms (exact)."""
    mat = pf.Material(7850.0, 2.07e11, 0.0)
    sec = pf.Section(16.5e-3, mat, wall_thickness=1.2e-3)
    p = line_properties(sec, oil)
    assert p.alpha == 0
    cf, cs = _axial_speeds(sec, oil)
    Ke = 1 / p.inv_Ke.real
    assert cf == pytest.approx(np.sqrt(Ke / 870.0), rel=1e-13)
    assert cs == pytest.approx(np.sqrt(2.07e11 / 7850.0), rel=1e-13)


def test_static_limit_of_field_matrix(tube, oil):
    """omega = 0: lateral block is the static Timoshenko cantilever relation.

    From rest at z = 0 with end shear Fx0 and moment My0, integrating sec. 3.1
    gives ux(l) = My0 l^2/(2 EI) - Fx0 l^3/(6 EI) + Fx0 l/(kGA) (exact polynomial).
    """
    p = line_properties(tube, oil)
    l = 0.8
    T = field_matrix(p, np.array([0.0]), l)[0]
    # EI and kappa G A from the raw inputs (seed tube: Ri 8.25 mm, e 1.2 mm,
    # E 207 GPa, nu 0.3), Cowper's kappa for a hollow circle
    Ri, Ro, E, nu = 8.25e-3, 9.45e-3, 2.07e11, 0.3
    m2 = (Ri / Ro) ** 2
    kappa = 6 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)
    EI = E * np.pi * (Ro ** 4 - Ri ** 4) / 4
    kGA = kappa * E / (2 * (1 + nu)) * np.pi * (Ro ** 2 - Ri ** 2)
    # columns: Fx (6), My (10); row ux (0)
    assert T[0, 10] == pytest.approx(l ** 2 / (2 * EI), rel=1e-14)
    assert T[0, 6] == pytest.approx(-l ** 3 / (6 * EI) + l / kGA, rel=1e-13)


@pytest.mark.parametrize("wall", ["thin", "thick"])
def test_orthotropic_hose_moduli(wall):
    """A hose whose axial, hoop and shear moduli are all different: each
    governs its own wave, checked by forced responses against closed forms
    with the moduli written out here.

    * Liquid: with nu = 0 the liquid decouples from the wall exactly, so the
      pressure per unit flow at a closed end of a column closed at the far
      end is ``-j Z0 cot(kL)``, ``Z0 = rho_f c / Af``, ``c = sqrt(Ke/rho_f)``
      with the hoop modulus only: thin wall ``1/Ke = 1/K + 2 Ri/(E_theta e)``
      (Korteweg), thick ``1/K + (2/E_theta)(Ro^2 + Ri^2)/(Ro^2 - Ri^2)``
      (Lame, nu = 0).  Changing the axial modulus tenfold changes nothing.
    * Torsion: a clamped-free hose under an end moment turns by
      ``tan(kL) / (G J k)``, ``k = omega sqrt(rho_t / G)``, with the given
      shear modulus G (not E / 2(1 + nu)).
    rtol 1e-9: exact models, rounding only.
    """
    fl = pf.Fluid(870.0, 1.4e9)
    Ri, e, L = 9.5e-3, 1.5e-3, 1.7       # e < D_o / 6: inside the thin-wall range
    Ro = Ri + e
    Ez, Eth, G, rho_t = 4e8, 1.5e9, 6e7, 1200.0
    f = np.array([3.0, 41.0, 97.0, 233.0])
    w = 2 * np.pi * f

    def hose(ez):
        rubber = pf.Material(rho_t, ez, 0.0, shear_modulus=G, hoop_modulus=Eth)
        return pf.Section(2 * Ri, rubber, wall_thickness=e, wall=wall)
    if wall == "thin":
        inv_Ke = 1 / 1.4e9 + 2 * Ri / (Eth * e)
    else:
        inv_Ke = 1 / 1.4e9 + (2 / Eth) * (Ro ** 2 + Ri ** 2) / (Ro ** 2 - Ri ** 2)
    c = np.sqrt(1 / (inv_Ke * 870.0))
    Af = np.pi * Ri ** 2
    for ez in (Ez, 10 * Ez):
        nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid="closed"),
                 pf.Node("B", (0, 0, L), fixed="all", fluid="closed")]
        m = pf.Model(fl, nodes, [pf.Hose("H", "A", "B", hose(ez))])
        H = pf.frequency_response(m, f, "A:q", "A:p")["A:p"].values
        np.testing.assert_allclose(H, -1j * 870.0 * c / Af / np.tan(w * L / c), rtol=1e-9)
    nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid="closed"),
             pf.Node("B", (0, 0, L), fluid="closed")]
    m = pf.Model(fl, nodes, [pf.Hose("H", "A", "B", hose(Ez))])
    th = pf.frequency_response(m, f, "B:mz", "B:rz")["B:rz"].values
    k = w * np.sqrt(rho_t / G)
    J = np.pi * (Ro ** 4 - Ri ** 4) / 2
    np.testing.assert_allclose(th, np.tan(k * L) / (G * J * k), rtol=1e-9)
