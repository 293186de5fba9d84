"""Global solver: completeness and multiplicity at high frequency, the plain
transfer-matrix product it must not rely on, identities of the forced response."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

import pipefsi as pf
from oracles.closed_forms import timoshenko_ss_frequencies

F_MAX = 2000.0


def _ss_pipe(tube, oil, L=4.0):
    """Pinned-pinned: u = 0 at both ends (and rz, to remove rigid torsion), bending moments free."""
    nodes = [pf.Node("A", (0, 0, 0), fixed=["ux", "uy", "uz", "rz"], fluid="closed"),
             pf.Node("B", (0, 0, L), fixed=["ux", "uy"], fluid="closed")]
    return pf.Model(oil, nodes, [pf.Pipe("P1", "A", "B", tube)])


def _timoshenko(tube, oil, L, f_max):
    """Closed-form pinned-pinned Timoshenko frequencies, with every section
    property computed here from the raw inputs (radii, E, nu, densities),
    not from pipefsi's derived properties."""
    Ri = tube.inner_diameter / 2
    Ro = Ri + tube.wall_thickness
    E, nu, rho_t = tube.material.youngs_modulus, tube.material.poisson_ratio, \
        tube.material.density
    G = E / (2 * (1 + nu))
    At, Af = np.pi * (Ro ** 2 - Ri ** 2), np.pi * Ri ** 2
    It, If = np.pi * (Ro ** 4 - Ri ** 4) / 4, np.pi * Ri ** 4 / 4
    m2 = (Ri / Ro) ** 2                       # Cowper (1966), hollow circle
    kappa = 6 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)
    m = rho_t * At + oil.density * Af
    r = rho_t * It + oil.density * If
    f = timoshenko_ss_frequencies(L, 200, E, G, kappa, It, At, m, r)
    return f[f < f_max]


@pytest.fixture(scope="module")
def ss_modes():
    oil = pf.Fluid(870.0, 1.4e9)
    steel = pf.Material(7850.0, 2.07e11, 0.3, name="steel")
    tube = pf.Section(16.5e-3, steel, wall_thickness=1.2e-3, name="tube")
    return tube, oil, pf.natural_frequencies(_ss_pipe(tube, oil), f_max=F_MAX)


def test_high_frequency_bending_complete_and_exact(ss_modes):
    """Seed pipe, 4 m, simply supported: every bending frequency to 2 kHz.

    Reference: Timoshenko closed form (docs/theory.md#closed-form-limits), each frequency
    twice (x and y planes).  Count exact; values within 1e-6 relative as the
    issue requires (measured ~1e-15: the closed-form field matrices are exact
    and the eigen-solver converges to rounding).
    """
    tube, oil, ds = ss_modes
    ref = np.repeat(_timoshenko(tube, oil, 4.0, F_MAX), 2)
    bend = ds.frequency.values[ds.kind.values == "bending"]
    assert bend.size == ref.size == 54
    np.testing.assert_allclose(bend, ref, rtol=1e-6)
    # multiplicity: every bending frequency appears exactly twice, in one multiplet
    mult = ds.multiplet.values[ds.kind.values == "bending"]
    assert np.all(mult[0::2] == mult[1::2])
    assert ds.residual.max() < 1e-8


def test_high_frequency_other_families(ss_modes):
    """Torsion modes of the same pipe, and no damping.

    The torsion problem (rz fixed at A, free at B) has ``f = (2n-1) c_T / 4L``
    (closed form, rtol 1e-9).  The axial/liquid modes are not checked here
    (an earlier docstring promised a count against an mpmath determinant
    that was never made); the axial block has its own exact tests in
    tests/test_validation_liquid.py (Delft Problem A, FDLL200).
    """
    tube, oil, ds = ss_modes
    G = tube.material.youngs_modulus / (2 * (1 + tube.material.poisson_ratio))
    cT = np.sqrt(G / tube.material.density)
    ref_t = (2 * np.arange(1, 40) - 1) * cT / (4 * 4.0)
    ref_t = ref_t[ref_t < F_MAX]
    tors = ds.frequency.values[ds.kind.values == "torsion"]
    np.testing.assert_allclose(tors, ref_t, rtol=1e-9)
    assert ds.damping_ratio.values.max() < 1e-12


def _product_determinant(tube, oil, L, f):
    """Plain TMM: det of the (u, M) x (theta, F) sub-block of expm(A_lat L)."""
    from pipefsi.elements.straight import BLOCKS, line_properties, system_matrix
    p = line_properties(tube, oil)
    idx = np.array(BLOCKS["lateral_x"])  # (ux, ry, Fx, My)
    out = []
    for fi in f:
        A = system_matrix(p, np.array([2 * np.pi * fi]))[0][np.ix_(idx, idx)].real
        T = sla.expm(A * L)
        out.append(np.linalg.det(T[np.ix_([0, 3], [1, 2])]))
    return np.array(out)


def test_plain_product_fails_where_solver_does_not(ss_modes):
    """What the solver must not rely on (docs/theory.md#field-equations, 7).

    The determinant of the plain transfer-matrix product finds the right
    roots at low frequency, where both are valid (agreement to 1e-6), and
    loses every digit above a few hundred Hz: its sign changes there no
    longer match the true count of bending roots.
    """
    tube, oil, ds = ss_modes
    ref = _timoshenko(tube, oil, 4.0, F_MAX)
    # low band: sign changes bracket the roots; refine by bisection
    f = np.linspace(1.0, 150.0, 3000)
    d = _product_determinant(tube, oil, 4.0, f)
    roots = []
    for i in np.flatnonzero(np.sign(d[:-1]) != np.sign(d[1:])):
        a, b = f[i], f[i + 1]
        da = d[i]
        for _ in range(40):
            mid = 0.5 * (a + b)
            dm = _product_determinant(tube, oil, 4.0, [mid])[0]
            if np.sign(dm) == np.sign(da):
                a, da = mid, dm
            else:
                b = mid
        roots.append(0.5 * (a + b))
    solver = ds.frequency.values[(ds.kind.values == "bending") & (ds.frequency.values < 150)][::2]
    np.testing.assert_allclose(roots, solver, rtol=1e-6)
    # high band: the product's sign changes are noise
    fh = np.linspace(600.0, F_MAX, 4000)
    dh = _product_determinant(tube, oil, 4.0, fh)
    changes = int(np.sum(np.sign(dh[:-1]) != np.sign(dh[1:])))
    true = int(np.sum((ref > 600.0) & (ref < F_MAX)))
    assert abs(changes - true) > 5, (changes, true)


def _l_frame(tube, oil, rotation=np.eye(3)):
    pos = {"A": (0, 0, 0), "B": (0, 0, 1.2), "C": (0.8, 0, 1.2), "D": (0.8, 0.5, 1.2)}
    pos = {k: tuple(rotation @ np.array(v, float)) for k, v in pos.items()}
    nodes = [pf.Node("A", pos["A"], fixed="all", fluid="closed"),
             pf.Node("B", pos["B"], mass=0.3, springs={"ux": 2e4}),
             pf.Node("C", pos["C"], dampers={}, springs={"uz": 5e4, "ry": 30.0}),
             pf.Node("D", pos["D"], fixed=["ux", "uy", "uz"], fluid="open")]
    els = [pf.Pipe("P1", "A", "B", tube), pf.Pipe("P2", "B", "C", tube), pf.Pipe("P3", "C", "D", tube)]
    return pf.Model(oil, nodes, els)


def test_reciprocity(tube, oil):
    """H_ij = H_ji for force-displacement pairs of a conservative model (Maxwell-Betti).

    Springs are along global axes and the frame is 3-D, so the check couples
    all families.  Tolerance 1e-9 relative: both sides come from the same
    well-conditioned sparse solve, rounding only.
    """
    m = _l_frame(tube, oil)
    f = np.array([3.0, 47.0, 133.0, 410.0])
    h1 = pf.frequency_response(m, f, "B:fy", "C:uz")["C:uz"].values
    h2 = pf.frequency_response(m, f, "C:fz", "B:uy")["B:uy"].values
    np.testing.assert_allclose(h1, h2, rtol=1e-9)
    h3 = pf.frequency_response(m, f, "B:mx", "C:ux")["C:ux"].values
    h4 = pf.frequency_response(m, f, "C:fx", "B:rx")["B:rx"].values
    np.testing.assert_allclose(h3, h4, rtol=1e-9)


def test_rotation_invariance(tube, oil):
    """Rotating the whole model leaves natural frequencies unchanged and
    rotates vector responses (objectivity).  rtol 1e-9: rounding only."""
    rng = np.random.default_rng(3)
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    if np.linalg.det(Q) < 0:
        Q[:, 0] *= -1
    base = _l_frame(tube, oil)
    # supports along global axes do not rotate with the model: compare with none
    def strip(model, R):
        nodes = [pf.Node(n.name, n.position, fixed=n.fixed if n.fixed == frozenset(
            ("ux", "uy", "uz", "rx", "ry", "rz")) else (), mass=n.mass, fluid=n.fluid)
            for n in model.nodes]
        return model.with_changes(nodes=nodes)
    m0 = strip(base, np.eye(3))
    m1 = strip(_l_frame(tube, oil, Q), Q)
    f0 = pf.natural_frequencies(m0, f_max=600.0).frequency.values
    f1 = pf.natural_frequencies(m1, f_max=600.0).frequency.values
    assert f0.size == f1.size > 10
    np.testing.assert_allclose(f1, f0, rtol=1e-9)
    f = np.array([20.0, 250.0])
    r0 = pf.frequency_response(m0, f, "C:fz", ["C:ux", "C:uy", "C:uz", "B:p"])
    # the same physical load in the rotated model: unit force along Q ez
    comps = []
    for dof in ("fx", "fy", "fz"):
        comps.append(pf.frequency_response(m1, f, f"C:{dof}", ["C:ux", "C:uy", "C:uz", "B:p"]))
    u1 = np.zeros((f.size, 3), complex)
    p1 = np.zeros(f.size, complex)
    for k, ds in enumerate(comps):
        wgt = Q[k, 2]
        u1 += wgt * np.stack([ds["C:ux"].values, ds["C:uy"].values, ds["C:uz"].values], axis=1)
        p1 += wgt * ds["B:p"].values
    u0 = np.stack([r0["C:ux"].values, r0["C:uy"].values, r0["C:uz"].values], axis=1)
    np.testing.assert_allclose(u1, u0 @ Q.T, rtol=1e-9, atol=1e-9 * np.abs(u0).max())
    np.testing.assert_allclose(p1, r0["B:p"].values, rtol=1e-9)


def test_flow_source_and_pressure_end_closed_forms():
    """Rigid-wall liquid column (nu = 0, wall fixed at the nodes, given c).

    Flow source q into a column closed at the far end: P/q = -j Z0 cot(kL);
    unit pressure at an open end, closed far end: P(L) = 1/cos(kL) (1-D
    acoustics, Z0 = rho c / Af, k = omega / c).  rtol 1e-9: exact model.
    """
    fl = pf.Fluid(1000.0, 2.2e9)
    mat = pf.Material(7850.0, 2.1e11, 0.0)
    sec = pf.Section(0.05, mat, wall_thickness=0.004, wave_speed=1200.0)
    L = 3.0
    f = np.array([7.0, 55.0, 123.0, 260.0])
    k = 2 * np.pi * f / 1200.0
    Z0 = 1000.0 * 1200.0 / sec.fluid_area
    for end in ("closed", "open"):
        nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid=end),
                 pf.Node("M", (0, 0, 1.1), fixed="all"),
                 pf.Node("B", (0, 0, L), fixed="all", fluid="closed")]
        m = pf.Model(fl, nodes, [pf.Pipe("P1", "A", "M", sec), pf.Pipe("P2", "M", "B", sec)])
        if end == "closed":
            H = pf.frequency_response(m, f, "A:q", ["A:p", "A:q", "P2@0.4:p"])
            np.testing.assert_allclose(H["A:p"].values, -1j * Z0 / np.tan(k * L), rtol=1e-9)
            np.testing.assert_allclose(H["A:q"].values, 1.0, rtol=1e-12)
            z = 1.1 + 0.4
            np.testing.assert_allclose(H["P2@0.4:p"].values,
                                       -1j * Z0 * np.cos(k * (L - z)) / np.sin(k * L), rtol=1e-9)
        else:
            H = pf.frequency_response(m, f, "A:p", ["B:p", "A:q"])
            np.testing.assert_allclose(H["B:p"].values, 1 / np.cos(k * L), rtol=1e-9)
            # flow into the line from the reservoir: q = j tan(kL) / Z0 per unit p
            np.testing.assert_allclose(H["A:q"].values, 1j * np.tan(k * L) / Z0, rtol=1e-9)


def test_errors_in_requests(tube, oil):
    m = _ss_pipe(tube, oil)
    with pytest.raises(pf.ModelError, match="unknown node"):
        pf.frequency_response(m, [10.0], "Q:fy", "A:uy")
    with pytest.raises(pf.ModelError, match="rigidly restrained"):
        pf.frequency_response(m, [10.0], "A:fx", "B:uy")
    with pytest.raises(pf.ModelError, match="unknown quantity"):
        pf.frequency_response(m, [10.0], "B:fz", "B:temperature")
    with pytest.raises(pf.ModelError, match="outside element"):
        pf.frequency_response(m, [10.0], "B:fz", "P1@7.0:p")
    with pytest.raises(pf.ModelError, match="open end"):
        pf.frequency_response(m, [10.0], "B:p", "B:uz")
    with pytest.raises(pf.ModelError, match="f_max"):
        pf.natural_frequencies(m, f_max=-1.0)


def test_internal_forces_and_moments_along_an_element(tube, oil):
    """A cantilever (clamped at A, z = 0 to L) under unit tip loads at a
    quasi-static frequency: statics of the part beyond the section gives
    the internal force and moment the downstream part exerts on the
    upstream one (the convention of pipefsi.state): tip force fx -> ``Fx(s)
    = 1``, ``My(s) = L - s``; tip force fy -> ``Fy = 1``, ``Mx = -(L - s)``;
    axial fz -> ``Fz = 1``; tip moment mz -> ``Mz = 1``, at five stations.
    At 1e-3 Hz the inertia forces are (f / f_1)^2 ~ 1e-8 of the static ones
    (first bending frequency ~12 Hz); rtol 1e-7."""
    L = 1.1
    nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid="closed"),
             pf.Node("B", (0, 0, L), fluid="closed")]
    m = pf.Model(oil, nodes, [pf.Pipe("P", "A", "B", tube)])
    s = np.array([0.0, 0.2, 0.55, 0.9, L])
    f = [1e-3]
    cases = {"B:fx": {"fx": np.ones(5), "my": L - s, "fy": 0 * s, "mx": 0 * s},
             "B:fy": {"fy": np.ones(5), "mx": -(L - s), "fx": 0 * s, "my": 0 * s},
             "B:fz": {"fz": np.ones(5), "mx": 0 * s, "my": 0 * s},
             "B:mz": {"mz": np.ones(5), "fx": 0 * s, "fy": 0 * s}}
    for exc, expect in cases.items():
        resp = [f"P@{x:g}:{q}" for q in expect for x in s]
        H = pf.frequency_response(m, f, exc, resp)
        for q, val in expect.items():
            got = np.array([H[f"P@{x:g}:{q}"].values[0] for x in s])
            np.testing.assert_allclose(got, val, rtol=1e-7, atol=1e-7 * L)


@pytest.mark.parametrize("example, element", [("system1.toml", "P1"), ("bend_with_flow.toml", "B1")])
def test_a_response_next_to_an_element_end_is_the_end_value(example, element):
    """A point 1e-12 to 1e-9 (relative) from an element's end was cut off as a sliver
    piece whose stiffness (~1/h^3) lost every digit: garbage (1e105) or a
    LinAlgError.  Such a point now comes from the end by a Taylor step: its
    response differs from the end's by the step, ~1e-9 relative and less."""
    m = pf.io.load(Path(__file__).resolve().parents[1] / "examples" / example)
    L = m.length(element)
    nodes = [nd.name for nd in m.nodes if not nd.fixed]
    f = [0.7, 3.0]
    qs = ("uy", "n", "fx", "p")
    for s_end, sign in ((0.0, 1.0), (L, -1.0)):
        locs = [f"{element}@{s_end + sign * rel * L!r}:{q}" for rel in (0.0, 1e-12, 1e-10, 1e-9)
                for q in qs] + [f"{element}@{0.5 * L!r}:{q}" for q in qs]
        H = pf.frequency_response(m, f, f"{nodes[0]}:fx", locs)
        for q in qs:
            ref = H[f"{element}@{s_end!r}:{q}"].values
            # the field's size along the element (it may vanish at a fixed end)
            scale = max(np.abs(ref).max(), np.abs(H[f"{element}@{0.5 * L!r}:{q}"].values).max())
            for rel in (1e-12, 1e-10, 1e-9):
                got = H[f"{element}@{s_end + sign * rel * L!r}:{q}"].values
                # the fields vary on the scale of a wavelength >> 1e-9 L: the change
                # over the step is ~1e-9 relative (1e-6 leaves room for a steep field)
                assert np.all(np.abs(got - ref) <= 1e-6 * scale), (q, rel, got, ref)
