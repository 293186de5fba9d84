"""Damping: loss factors, laminar wall friction, dampers, energy balance, bandwidths."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pipefsi as pf
from pipefsi.elements.straight import line_properties, womersley_density


def test_womersley_density_against_mpmath():
    """rho_v = rho_f / (1 - 2 J1(k)/(k J0(k))), k = Ri sqrt(-j omega / nu) (docs/theory.md
    #damping-and-friction) evaluated by mpmath at 30 digits, from k ~ 1e-4 (Poiseuille) to
    |k| ~ 1e3 (thin boundary layer); rtol 1e-12."""
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 30
    fl = pf.Fluid(870.0, 1.4e9, viscosity=0.05)
    sec = pf.Section(0.0165, pf.Material(7850.0, 2.07e11, 0.3), wall_thickness=0.0012)
    p = line_properties(sec, fl)
    nu = 0.05 / 870.0
    for w in [1e-5, 0.3, 7.0, 300.0, 6e3, 5e5, 4e7, 2e3 + 800j]:
        k = mp.mpf(p.Ri) * mp.sqrt(-1j * mp.mpc(w) / nu)
        ref = 870.0 / (1 - 2 * mp.besselj(1, k) / (k * mp.besselj(0, k)))
        got = complex(womersley_density(p, np.array([w]))[0])
        assert abs(got - complex(ref)) <= 1e-12 * abs(complex(ref)), w
    # limits: Poiseuille and inviscid
    w = 1e-6
    assert complex(womersley_density(p, np.array([w]))[0]) == pytest.approx(
        8 * 0.05 / (1j * w * p.Ri ** 2), rel=1e-6)
    assert complex(womersley_density(p, np.array([1e9]))[0]).real == pytest.approx(870.0, rel=1e-3)


def test_friction_column_complex_roots():
    """Closed-closed liquid column in a rigid pipe with laminar friction:
    ``omega sqrt(rho_v(omega) / Ke) = n pi / L`` (1-D, docs/theory.md#damping-and-friction with
    ``uz = 0``), roots by mpmath.findroot from the inviscid ones; rtol 1e-9.

    The wall is made rigid by a huge modulus (its axial waves are far above
    the band, its motion negligible), the liquid stiffness set by the wave
    speed; every liquid mode is damped (Im omega > 0).
    """
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 30
    mu, rho, c, L = 0.05, 870.0, 1200.0, 3.0
    fl = pf.Fluid(rho, 1.4e9, viscosity=mu)
    wall = pf.Material(1e-3, 1e20, 0.0)
    sec = pf.Section(0.008, wall, wall_thickness=0.002, wave_speed=c)
    nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid="closed"),
             pf.Node("B", (0, 0, L), fixed="all", fluid="closed")]
    model = pf.Model(fl, nodes, [pf.Pipe("P", "A", "B", sec)])
    ds = pf.natural_frequencies(model, f_max=800.0, max_damping_ratio=0.5)
    liq = np.asarray(ds.omega.values)[ds.kind.values == "liquid"]
    Ke = rho * c ** 2
    Ri = 0.004
    nu = mu / rho

    def rho_v(w):
        k = Ri * mp.sqrt(-1j * w / nu)
        return rho / (1 - 2 * mp.besselj(1, k) / (k * mp.besselj(0, k)))
    ref = []
    for n in range(1, 6):
        w0 = n * math.pi * c / L
        ref.append(complex(mp.findroot(lambda w: w * mp.sqrt(rho_v(w) / Ke) - n * mp.pi / L,
                                       mp.mpc(w0, 1.0))))
    ref = np.array([r for r in ref if r.real < 2 * math.pi * 800.0])
    assert liq.size == ref.size >= 3
    np.testing.assert_allclose(liq, ref, rtol=1e-9)
    assert np.all(liq.imag > 0)


def test_loss_factor_scales_structural_eigenvalues():
    """A loss factor eta on every wall modulus of a liquid-free structure scales
    each eigenvalue by sqrt(1 + j eta) exactly (omega^2 multiplies the mass,
    (1 + j eta) every stiffness).  The liquid is made negligible (density 1e-9)
    so the modes are purely structural; rtol 1e-9."""
    fl = pf.Fluid(1e-9, 1e18)
    ds = {}
    for eta in (0.0, 0.05):
        mat = pf.Material(7850.0, 2.07e11, 0.3, loss_factor=eta)
        sec = pf.Section(0.0165, mat, wall_thickness=0.0012)
        nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid="closed"),
                 pf.Node("B", (0, 0, 0.8)),
                 pf.Node("C", (0.5, 0, 0.8), fixed=["ux", "uy", "uz"], fluid="closed")]
        m = pf.Model(fl, nodes, [pf.Pipe("P1", "A", "B", sec), pf.Pipe("P2", "B", "C", sec)])
        ds[eta] = np.asarray(pf.natural_frequencies(m, f_max=900.0).omega.values)
    w0, w1 = ds[0.0], ds[0.05]
    assert w0.size == w1.size > 5
    np.testing.assert_allclose(w1, w0 * np.sqrt(1 + 0.05j), rtol=1e-9)


def _damped_frame():
    fl = pf.Fluid(870.0, 1.4e9)
    mat = pf.Material(7850.0, 2.07e11, 0.3)
    sec = pf.Section(0.0165, mat, wall_thickness=0.0012)
    nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid="closed"),
             pf.Node("B", (0, 0, 0.9), dampers={"ux": 30.0, "uy": 20.0}, springs={"ux": 1e4}),
             pf.Node("V1", (0.6, 0, 0.9)), pf.Node("V2", (0.6, 0, 0.9)),
             pf.Node("C", (0.6, 0.7, 0.9), fixed=["ux", "uy", "uz"], fluid="closed",
                     dampers={"rx": 0.5})]
    els = [pf.Pipe("P1", "A", "B", sec), pf.Pipe("P2", "B", "V1", sec),
           pf.Orifice("O", "V1", "V2", resistance=3e8), pf.Pipe("P3", "V2", "C", sec)]
    return pf.Model(fl, nodes, els)


def test_power_in_equals_power_dissipated():
    """Time-averaged power of a unit force, (1/2) Re(conj(f) v), equals the power
    dissipated in the dampers, (1/2) c |v|^2, and the orifice, (1/2) R |Q|^2
    (energy balance of a model whose only losses are these); rtol 1e-9."""
    m = _damped_frame()
    f = np.array([12.0, 55.0, 140.0, 333.0])
    w = 2 * np.pi * f
    for exc, own in (("B:fy", "B:vy"), ("V1:fx", "V1:vx"), ("C:mx", "C:rx")):
        resp = list(dict.fromkeys([own, "B:vx", "B:vy", "C:rx", "P2@0.6:q"]))
        H = pf.frequency_response(m, f, exc, resp)
        v_own = H[own].values * (1j * w if own.endswith("rx") else 1.0)  # angular velocity
        p_in = 0.5 * np.real(v_own)
        p_d = (0.5 * 30.0 * np.abs(H["B:vx"].values) ** 2 + 0.5 * 20.0 * np.abs(H["B:vy"].values) ** 2
               + 0.5 * 0.5 * np.abs(1j * w * H["C:rx"].values) ** 2
               + 0.5 * 3e8 * np.abs(H["P2@0.6:q"].values) ** 2)
        np.testing.assert_allclose(p_in, p_d, rtol=1e-9)


def test_damped_reciprocity():
    """Reciprocity holds for damped models too (symmetric damping): H_ij = H_ji; rtol 1e-9."""
    m = _damped_frame()
    f = np.array([9.0, 77.0, 250.0])
    a = pf.frequency_response(m, f, "B:fy", "V1:uz")["V1:uz"].values
    b = pf.frequency_response(m, f, "V1:fz", "B:uy")["B:uy"].values
    np.testing.assert_allclose(a, b, rtol=1e-9)


def test_half_power_bandwidth_matches_damping_ratio():
    """Single-DOF-like model (mass on spring and damper carried by a stiff,
    light pipe): the half-power bandwidth of the velocity response equals
    2 zeta f_n exactly for a single-DOF system; zeta from natural_frequencies.
    rtol 1e-5 (the carrier pipe's compliance, 1e-7).

    The carrier is stiff (lateral 12 EI / L^3 ~ 3e10 N/m against k = 8e4)
    but not extremely so: with a contrast C the node system's rounding moves
    the eigenvalue by ~eps C and zeta by ~eps C / zeta (docs/solver.md,
    limits). At E = 1e18 (C ~ 3e9) that is ~1e-4 of zeta: two correct
    codes then differ by 3e-5 (measured), which says nothing about damping;
    at E = 1e14 (C ~ 3e5) it is ~1e-8."""
    light = pf.Material(1e-3, 1e14, 0.3)
    sec = pf.Section(0.02, light, wall_thickness=0.004)
    M, k, c = 2.0, 8e4, 4.0
    nodes = [pf.Node("A", (0, 0, 0), fixed=["ux", "uz", "rx", "ry", "rz"], fluid="closed",
                     springs={"uy": k}, dampers={"uy": c}),
             pf.Node("B", (0, 0, 0.1), fixed=["ux", "uz", "rx", "ry", "rz"], fluid="closed", mass=M)]
    model = pf.Model(pf.Fluid(1e-3, 1e14), nodes, [pf.Pipe("P", "A", "B", sec)])
    ds = pf.natural_frequencies(model, f_max=100.0, max_damping_ratio=0.5)
    zeta = float(ds.damping_ratio.values[0])
    fn = math.sqrt(k / M) / (2 * math.pi)
    f = np.linspace(0.9 * fn, 1.1 * fn, 20001)
    v = np.abs(pf.frequency_response(model, f, "B:fy", "B:vy")["B:vy"].values)
    level = v.max() / math.sqrt(2)
    i0, i1 = np.flatnonzero(v >= level)[[0, -1]]
    # the half-power crossings, linearly interpolated between grid points (the
    # grid step is 1e-3 of the bandwidth; |v| is smooth there, so the
    # interpolation error is ~1e-6 of it and the tolerance is the physics'
    # and the solver's, not the grid's: measured 1.9e-6)
    lo = f[i0 - 1] + (level - v[i0 - 1]) / (v[i0] - v[i0 - 1]) * (f[i0] - f[i0 - 1])
    hi = f[i1] + (v[i1] - level) / (v[i1] - v[i1 + 1]) * (f[i1 + 1] - f[i1])
    bw = hi - lo
    assert bw == pytest.approx(2 * zeta * fn, rel=1e-5)


def test_uniform_loss_factor_scales_every_fsi_eigenvalue():
    """The same loss factor on the wall moduli and the liquid's bulk modulus
    multiplies every compliance by 1/(1 + j eta): all eigenvalues of a
    fluid-structure model without springs or accumulators scale by
    sqrt(1 + j eta) exactly -- the frequency-domain uniform damping ratio
    (about eta/2) for users who only know one.  rtol 1e-9."""
    out = {}
    for eta in (0.0, 0.04):
        fl = pf.Fluid(870.0, 1.4e9, loss_factor=eta)
        mat = pf.Material(7850.0, 2.07e11, 0.3, loss_factor=eta)
        sec = pf.Section(0.0165, mat, wall_thickness=0.0012)
        nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid="closed"), pf.Node("B", (0, 0, 1.1)),
                 pf.Node("C", (0.7, 0, 1.1), fixed=["ux", "uy", "uz"], fluid="open")]
        m = pf.Model(fl, nodes, [pf.Pipe("P1", "A", "B", sec), pf.Pipe("P2", "B", "C", sec)])
        out[eta] = pf.natural_frequencies(m, f_max=700.0)
    w0, w1 = np.asarray(out[0.0].omega.values), np.asarray(out[0.04].omega.values)
    assert w0.size == w1.size > 5 and "liquid" in set(out[0.0].kind.values)
    np.testing.assert_allclose(w1, w0 * np.sqrt(1 + 0.04j), rtol=1e-9)
    zeta = np.sin(0.5 * np.arctan(0.04))
    np.testing.assert_allclose(out[0.04].damping_ratio.values, zeta, rtol=1e-9)


def test_strongly_damped_mode_is_found():
    """Damping ratio 0.6 (closed form of the mass-spring-damper carried by a stiff,
    light pipe) is found when searched for (max_damping_ratio=0.8); rtol 1e-6."""
    light = pf.Material(1e-3, 1e18, 0.3)
    sec = pf.Section(0.02, light, wall_thickness=0.004)
    M, k = 2.0, 8e4
    c = 0.6 * 2 * math.sqrt(k * M)
    nodes = [pf.Node("A", (0, 0, 0), fixed=["ux", "uz", "rx", "ry", "rz"], fluid="closed",
                     springs={"uy": k}, dampers={"uy": c}),
             pf.Node("B", (0, 0, 0.1), fixed=["ux", "uz", "rx", "ry", "rz"], fluid="closed", mass=M)]
    model = pf.Model(pf.Fluid(1e-3, 1e18), nodes, [pf.Pipe("P", "A", "B", sec)])
    ds = pf.natural_frequencies(model, f_max=100.0, max_damping_ratio=0.8)
    assert ds.sizes["mode"] == 1
    assert float(ds.damping_ratio.values[0]) == pytest.approx(0.6, rel=1e-6)
    w = complex(ds.omega.values[0])
    assert w.real == pytest.approx(math.sqrt(k / M) * 0.8, rel=1e-6)


def test_orifice_operating_point_and_laminar_neck():
    """R = rho Q_mean / (Cd^2 A^2) (turbulent law linearised) and the laminar neck
    resistance 128 mu l / (pi d^4) (Poiseuille); exact formulas."""
    fl = pf.Fluid(870.0, 1.4e9, viscosity=0.05)
    o = pf.Orifice("V", "A", "B", discharge_coefficient=0.7, diameter=0.004, mean_flow=2e-4)
    A = math.pi * 0.004 ** 2 / 4
    assert o.linear_resistance(fl) == pytest.approx(870.0 * 2e-4 / (0.49 * A ** 2), rel=1e-14)
    acc = pf.Accumulator(0.2e6, 0.32e-3, 1e6, neck_length=0.05, neck_diameter=0.012)
    assert acc.resistance(fl) == pytest.approx(128 * 0.05 * 0.05 / (math.pi * 0.012 ** 4), rel=1e-14)
    assert acc.resistance(pf.Fluid(870.0, 1.4e9)) == 0.0
    with pytest.raises(pf.ModelError, match="operating point"):
        pf.Orifice("V", "A", "B", resistance=1e9, diameter=0.004)
    with pytest.raises(pf.ModelError, match="all of"):
        pf.Orifice("V", "A", "B", diameter=0.004)


def test_friction_acts_on_the_relative_motion_of_liquid_and_wall():
    """A short closed pipe full of viscous oil rides on an axial spring as a
    rigid body.  Wall friction depends on the liquid's motion *relative to
    the wall*; here the liquid moves with the wall up to its compressibility,
    so the mode is ``f = sqrt(k / (m_wall + m_liquid)) / 2 pi`` (closed form,
    rigid body) and almost undamped: the relative motion is of order (f /
    f_column)^2 ~ 1e-4, the dissipation its square.  Friction taken on the
    absolute liquid velocity would resist the whole liquid's motion at
    17 Hz, where the Stokes layer (sqrt(2 nu / omega) ~ 1 mm) is an eighth
    of the radius: a damping ratio far above 1e-5.
    Frequency rtol 5e-4 (the compressibility and wall-strain corrections,
    (f/f_column)^2 ~ 1e-4); damping ratio < 1e-5."""
    oil = pf.Fluid(870.0, 1.4e9, viscosity=0.05)
    steel = pf.Material(7850.0, 2.07e11, 0.3)
    tube = pf.Section(16.5e-3, steel, wall_thickness=1.2e-3)
    L, k = 0.5, 4e3
    held = ["ux", "uy", "rx", "ry", "rz"]
    nodes = [pf.Node("A", (0, 0, 0), fixed=held, springs={"uz": k}, fluid="closed"),
             pf.Node("B", (0, 0, L), fixed=held, fluid="closed")]
    m = pf.Model(oil, nodes, [pf.Pipe("P", "A", "B", tube)])
    Ri, Ro = 16.5e-3 / 2, 16.5e-3 / 2 + 1.2e-3
    mass = (7850.0 * np.pi * (Ro ** 2 - Ri ** 2) + 870.0 * np.pi * Ri ** 2) * L
    f0 = math.sqrt(k / mass) / (2 * math.pi)
    ds = pf.natural_frequencies(m, f_max=3 * f0, max_damping_ratio=0.5)
    assert ds.sizes["mode"] == 1
    assert float(ds.frequency.values[0]) == pytest.approx(f0, rel=5e-4)
    assert abs(float(ds.damping_ratio.values[0])) < 1e-5
