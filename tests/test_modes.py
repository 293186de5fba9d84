"""Mode shapes: interpolation inside elements, normalisation, multiplicity, labels."""

from __future__ import annotations

import numpy as np
import pytest

import pipefsi as pf


@pytest.fixture(scope="module")
def ss():
    oil = pf.Fluid(870.0, 1.4e9)
    steel = pf.Material(7850.0, 2.07e11, 0.3)
    tube = pf.Section(16.5e-3, steel, wall_thickness=1.2e-3)
    L = 2.0
    nodes = [pf.Node("A", (0, 0, 0), fixed=["ux", "uy", "uz", "rz"], fluid="closed"),
             pf.Node("M", (0, 0, 0.7)),
             pf.Node("B", (0, 0, L), fixed=["ux", "uy"], fluid="closed")]
    model = pf.Model(oil, nodes, [pf.Pipe("P1", "A", "M", tube), pf.Pipe("P2", "M", "B", tube)])
    modes = pf.natural_frequencies(model, f_max=400.0)
    return model, modes, L


def test_simply_supported_shapes_are_sines(ss):
    """Pinned-pinned Timoshenko modes have u(z) ~ sin(n pi z / L) exactly.

    Each double mode spans the x and y planes; the pair's displacement at 41
    stations (interpolated inside the elements with the local field matrix)
    must lie in span{sin(n pi z/L) e_x, sin(n pi z/L) e_y} to 1e-9 relative.
    """
    model, modes, L = ss
    bend = np.flatnonzero(modes.kind.values == "bending")
    shapes = pf.mode_shapes(model, modes.isel(mode=bend), points_per_element=21)
    z = shapes.z.values
    for n, pair in enumerate(range(0, bend.size, 2), start=1):
        u = shapes.state.values[pair:pair + 2, :, 0:2]          # (2, stations, xy)
        s = np.sin(n * np.pi * z / L)
        for j in range(2):
            for c in range(2):
                comp = u[j, :, c]
                a = (comp @ s) / (s @ s)
                assert np.abs(comp - a * s).max() <= 1e-9 * np.abs(u).max()


def test_node_states_agree_and_normalisation(ss):
    """mode_shapes at element ends equals natural_frequencies' node_state;
    every mode is mass-normalised: ``int (rho_t At |uz|^2 + rho_f Af |w|^2
    + m |u_perp|^2 + r |theta_perp|^2 + rho_t J |theta_z|^2) dz = 1`` (the
    modal kinetic energy at |omega| = 1 is 1/4), with the line densities
    computed here from the geometry and the integral by Simpson's rule on
    201 stations per element (error ~(h k)^4 / 180 < 1e-7 for these modes).
    pipefsi integrates by 4-point Gauss on the solver's pieces: measured
    differences <= 6.7e-6 (387 Hz pair); rtol 2e-5.  Before the fix of
    ``analysis._normalise`` (it interpolated inside pieces with the field
    matrix of omega = 1 rad/s instead of the mode's) this check found
    errors up to 15 % that depended on f_max."""
    model, modes, _ = ss
    Ri, Ro = 16.5e-3 / 2, 16.5e-3 / 2 + 1.2e-3
    Af, At = np.pi * Ri ** 2, np.pi * (Ro ** 2 - Ri ** 2)
    It, If = np.pi * (Ro ** 4 - Ri ** 4) / 4, np.pi * Ri ** 4 / 4
    rho_t, rho_f = 7850.0, 870.0
    total = np.zeros(modes.sizes["mode"])
    for el in ("P1", "P2"):
        L = model.length(el)
        z = np.linspace(0.0, L, 201)
        sh = pf.mode_shapes(model, modes, points=[(el, float(x)) for x in z]).state.values
        ux, uy, uz, rx, ry, rz, zeta = (sh[..., k] for k in (0, 1, 2, 3, 4, 5, 13))
        w = uz + zeta / Af
        dens = (rho_t * At * abs(uz) ** 2 + rho_f * Af * abs(w) ** 2
                + (rho_t * At + rho_f * Af) * (abs(ux) ** 2 + abs(uy) ** 2)
                + (rho_t * It + rho_f * If) * (abs(rx) ** 2 + abs(ry) ** 2)
                + rho_t * 2 * It * abs(rz) ** 2)
        from scipy.integrate import simpson
        total += simpson(dens, x=z, axis=1)
    np.testing.assert_allclose(total, 1.0, rtol=2e-5)
    shapes = pf.mode_shapes(model, modes, points=[("P1", 0.7), ("P2", 0.0), ("P2", 1.3)])
    ns = modes.node_state.sel(node="M").values
    np.testing.assert_allclose(shapes.state.values[:, 0], ns, rtol=0, atol=1e-9 * np.abs(ns).max())
    np.testing.assert_allclose(shapes.state.values[:, 1], ns, rtol=0, atol=1e-9 * np.abs(ns).max())
    shares = modes.energy_share.values
    np.testing.assert_allclose(shares.sum(axis=1), 1.0, rtol=1e-12)
    assert set(modes.kind.values) <= {"bending", "liquid", "axial", "torsion", "lumped"}


def test_mode_shapes_rejects_points_outside(ss):
    model, modes, _ = ss
    with pytest.raises(pf.ModelError, match="outside element"):
        pf.mode_shapes(model, modes.isel(mode=[0]), points=[("P1", 5.0)])


def test_liquid_mode_labels_and_pressure_shape():
    """Closed-closed liquid column with a rigid (nu = 0, axially fixed) wall:
    mode n is a pressure mode with P(z) ~ cos(n pi z / L) (1-D acoustics);
    labelled "liquid" with > 99.9 % of its energy in the axial liquid motion."""
    fl = pf.Fluid(1000.0, 2.2e9)
    mat = pf.Material(7850.0, 2.1e11, 0.0)
    sec = pf.Section(0.05, mat, wall_thickness=0.004, wave_speed=1200.0)
    L = 3.0
    nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid="closed"),
             pf.Node("B", (0, 0, L), fixed="all", fluid="closed")]
    model = pf.Model(fl, nodes, [pf.Pipe("P", "A", "B", sec)])
    modes = pf.natural_frequencies(model, f_max=450.0)
    liq = np.flatnonzero(modes.kind.values == "liquid")
    np.testing.assert_allclose(modes.frequency.values[liq], [200.0, 400.0], rtol=1e-10)
    assert np.all(modes.energy_share.sel(energy_kind="axial_liquid").values[liq] > 0.999)
    shapes = pf.mode_shapes(model, modes.isel(mode=liq), points_per_element=31)
    z = shapes.distance.values
    for n, j in zip((1, 2), range(2)):
        p = shapes.state.values[j, :, 12]
        c = np.cos(n * np.pi * z / L)
        a = (p @ c) / (c @ c)
        assert np.abs(p - a * c).max() <= 1e-9 * np.abs(p).max()


def test_every_result_variable_has_units_and_long_name(ss):
    model, modes, _ = ss
    shapes = pf.mode_shapes(model, modes.isel(mode=[0]), points_per_element=3)
    H = pf.frequency_response(model, [10.0, 20.0], "M:fy", ["M:uy", "P1@0.2:p"])
    for ds in (modes, shapes, H):
        for name, var in ds.variables.items():
            assert "units" in var.attrs and "long_name" in var.attrs, name
    assert H.frequency.attrs["units"] == "Hz" and modes.frequency.attrs["units"] == "Hz"


@pytest.mark.parametrize("band", [(0.0, 900.0), (250.0, 900.0), (450.0, 1100.0),
                                  (610.0, 790.0)])
def test_f_min_bands_against_closed_form(band):
    """natural_frequencies on [f_min, f_max] returns exactly the modes inside.

    A closed-closed liquid column (c = 1200 m/s given, L = 3 m) in a wall
    that is massless and rigid (density 1e-3 kg/m^3, E = 1e18 Pa, nu = 0:
    every structural mode lies far above 1e6 Hz): its whole spectrum is
    ``n c / 2L = 200 n`` Hz.  Every mode in the band, with its count,
    rtol 1e-10 (exact model); a band with none inside ([610, 790]) is empty.
    """
    f_min, f_max = band
    fl = pf.Fluid(1000.0, 2.2e9)
    mat = pf.Material(1e-3, 1e18, 0.0)
    sec = pf.Section(0.05, mat, wall_thickness=0.004, wave_speed=1200.0)
    nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid="closed"),
             pf.Node("B", (0, 0, 3.0), fixed="all", fluid="closed")]
    model = pf.Model(fl, nodes, [pf.Pipe("P", "A", "B", sec)])
    ds = pf.natural_frequencies(model, f_max=f_max, f_min=f_min)
    ref = 200.0 * np.arange(1, 10)
    ref = ref[(ref >= f_min) & (ref <= f_max)]
    assert ds.sizes["mode"] == ref.size
    np.testing.assert_allclose(ds.frequency.values, ref, rtol=1e-10)


def test_damped_mode_shapes_and_energy_shares():
    """A column open to a reservoir at z = 0 (P = 0), an accumulator with a
    lossy neck at the closed end z = L, in a nu = 0 wall held at the nodes
    (the liquid decouples from the wall exactly): the damped modes have
    complex omega, and each one's pressure is ``P(z) ~ sin(k z)`` with the
    complex ``k = omega / c``; the liquid displacement ``w = P' / (rho_f
    omega^2)``.  Energy shares (kinetic, at |omega|): liquid ``rho_f Af
    int |w|^2 dz`` against the neck's ``Ln |Af w(L)|^2`` (the volume the
    liquid pushes into the accumulator), with the integral by Simpson's rule
    on 401 points (error < 1e-10).  Shapes rtol 1e-8 of the largest value,
    shares 1e-6 (the solver's 4-point Gauss quadrature per piece, cf. the
    normalisation test); the wall takes no energy (< 1e-12)."""
    from scipy.integrate import simpson
    fl = pf.Fluid(870.0, 1.4e9)
    mat = pf.Material(7850.0, 2.1e11, 0.0)
    c, L = 1300.0, 2.5
    sec = pf.Section(0.02, mat, wall_thickness=0.003, wave_speed=c)
    Af = np.pi * 0.01 ** 2
    acc = pf.Accumulator(0.2e6, 0.32e-3, 0.5e6, neck_inertance=4e5, neck_resistance=2e7)
    nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid="open"),
             pf.Node("B", (0, 0, L), fixed="all", fluid="closed", accumulator=acc)]
    model = pf.Model(fl, nodes, [pf.Pipe("P", "A", "B", sec)])
    ds = pf.natural_frequencies(model, f_max=600.0, max_damping_ratio=0.5)
    liq = np.flatnonzero(np.abs(ds.damping_ratio.values) > 1e-6)    # the damped (liquid) modes
    assert liq.size >= 3
    z = np.linspace(0.0, L, 401)
    sh = pf.mode_shapes(model, ds.isel(mode=liq), points=[("P", float(x)) for x in z])
    for j, w in enumerate(ds.omega.values[liq]):
        k = w / c
        P = sh.state.values[j, :, 12]
        ref = np.sin(k * z)
        a = (np.conj(ref) @ P) / (np.conj(ref) @ ref)
        assert np.abs(P - a * ref).max() <= 1e-8 * np.abs(P).max()
        wl = a * k * np.cos(k * z) / (870.0 * w ** 2)
        e_liq = 870.0 * Af * simpson(np.abs(wl) ** 2, x=z)
        e_neck = 4e5 * np.abs(Af * wl[-1]) ** 2
        share = ds.energy_share.isel(mode=liq[j])
        assert float(share.sel(energy_kind="axial_liquid")) == pytest.approx(
            e_liq / (e_liq + e_neck), rel=1e-6)
        assert float(share.sel(energy_kind="lumped")) == pytest.approx(
            e_neck / (e_liq + e_neck), rel=1e-6)
        assert float(share.sel(energy_kind="axial_wall")) < 1e-12
