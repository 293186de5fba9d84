"""Mean flow (docs/flow.md): field equations, end stiffness, eigensolver, stability, I/O.

Every reference here is computed independently of pipefsi's flow kernel:
scipy / mpmath matrix exponentials, the Euler-Bernoulli characteristic
equation of the gyroscopic pipe solved with mpmath, a Galerkin solution in
sine modes, and the convected acoustic modes of a duct.
"""

from __future__ import annotations

import dataclasses
import math

import mpmath as mp
import numpy as np
import pytest
import scipy.linalg as sl

from pipefsi import ModelError
from pipefsi.errors import RangeWarning
from pipefsi.analysis import divergence_count, flow_stability, has_mean_flow, natural_frequencies
from pipefsi.elements.flow import (flow_field_matrices, flow_stiffness, flow_system_matrix,
                                   general_stiffness_from_transfer)
from pipefsi.elements.line import FlowKernel, StraightKernel, line_kernel
from pipefsi.elements.stiffness import END_ORDER, END_SIGN
from pipefsi.elements.straight import BLOCKS, line_properties, system_matrix
from pipefsi.io.modelfile import dumps, loads
from pipefsi.materials import Fluid, Material, Section
from pipefsi.model import Bend, Model, Node, Pipe

STEEL = Material(7800.0, 2.0e11, 0.3, name="steel")
WATER = Fluid(1000.0, 2.2e9)
SEC = Section(0.021, STEEL, wall_thickness=0.002, name="d21")
L = 20.0


def _beam():
    ro, ri = 0.0125, 0.0105
    EI = 2.0e11 * math.pi / 4 * (ro ** 4 - ri ** 4)
    M = 1000.0 * math.pi * ri ** 2
    m = 7800.0 * math.pi * (ro ** 2 - ri ** 2) + M
    return EI, m, M


def _quartic_roots(coeffs, **kw):
    """``mpmath.polyroots`` of descending ``coeffs`` (mpmath 1.4 deprecates the
    order that 1.3, the oldest supported, needs)."""
    import warnings

    import mpmath as mp
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return mp.polyroots(coeffs, **kw)


def _line(V, ends="pinned"):
    fa, fb = {"pinned": (("ux", "uy", "uz", "rz"), ("ux", "uy", "uz")),
              "clamped": (("ux", "uy", "uz", "rx", "ry", "rz"), ("ux", "uy", "uz", "rx", "ry"))}[ends]
    return Model(WATER, [Node("A", (0, 0, 0), fixed=fa, fluid="closed"),
                         Node("B", (0, 0, L), fixed=fb, fluid="closed")],
                 [Pipe("P", "A", "B", SEC, mean_velocity=V)])


def _u_to_V(u):
    EI, _, M = _beam()
    return u / L * math.sqrt(EI / M)


# ---------------------------------------------------------------- kernel
def test_zero_velocity_takes_todays_path():
    """V = 0 builds the closed-form straight kernel (today's code, unchanged),
    and the flow equations at V = 0 are the equations at rest, with friction too."""
    p = line_properties(SEC, WATER)
    assert isinstance(line_kernel(p, 0.0, 0.0), StraightKernel)
    assert isinstance(line_kernel(p, 0.0, 3.0), FlowKernel)
    visc = line_properties(SEC, Fluid(1000.0, 2.2e9, viscosity=1e-3))
    w = np.array([0.5, 30.0, 900.0 + 40j])
    for q in (p, visc):
        A0, A1 = system_matrix(q, w), flow_system_matrix(q, 0.0, w)
        # same terms, same operations up to a division by 1: rounding only
        assert np.max(np.abs(A1 - A0)) <= 1e-15 * np.max(np.abs(A0))


def test_flow_field_matrix_against_scipy_expm():
    p = line_properties(SEC, Fluid(1000.0, 2.2e9, viscosity=1e-3))
    w = np.array([2.0, 150.0, 800.0 - 60j])
    h = 0.7
    T = flow_field_matrices(p, 12.0, w, np.array([h]))[:, 0]
    A = flow_system_matrix(p, 12.0, w)
    for i in range(w.size):
        ref = sl.expm(A[i] * h)
        # both are backward stable Pade algorithms on matrices with |lambda| h < 3:
        # agreement to a few ulps of the largest entry of each block
        for idx in BLOCKS.values():
            ix = np.array(idx)
            blk = ref[ix[:, None], ix[None, :]]
            assert np.allclose(T[i][ix[:, None], ix[None, :]], blk, rtol=1e-11,
                               atol=1e-12 * np.abs(blk).max())


def _euler_props():
    """Coefficients of the Euler-Bernoulli limit: no shear flexibility, no rotary inertia."""
    return dataclasses.replace(line_properties(SEC, WATER), kGA=1e40, r=0.0)


def test_halving_stiffness_against_mpmath_transfer():
    """The whole element's end stiffness (pieces joined by halving) against K from
    T = expm(A L) in 60-digit arithmetic (where the growing exponential is harmless)."""
    p = line_properties(SEC, WATER)
    V, Lseg = 9.0, 6.0
    w = np.array([4.0 + 0.3j])
    kmax = FlowKernel(p, V).max_wavenumber(10.0)
    K, _ = flow_stiffness(p, V, w, np.array([Lseg]), kmax)
    A = flow_system_matrix(p, V, w)[0]
    s = END_SIGN
    with mp.workdps(60):
        Ae = mp.matrix((A[END_ORDER[:, None], END_ORDER[None, :]] * (s[:, None] * s[None, :])).tolist())
        Te = mp.expm(Ae * Lseg)
        T = np.array([[complex(Te[i, j]) for j in range(14)] for i in range(14)])
    # rebuild K from the high-precision T in double (T12 inverted in mpmath)
    with mp.workdps(60):
        T12 = Te[:7, 7:]
        iT12 = T12 ** -1
        K11 = iT12 * Te[:7, :7]
        K21 = Te[7:, :7] - Te[7:, 7:] * K11
        K22 = Te[7:, 7:] * iT12
        Kref = np.zeros((14, 14), complex)
        for i in range(7):
            for j in range(7):
                Kref[i, j] = complex(K11[i, j])
                Kref[i, 7 + j] = -complex(iT12[i, j])
                Kref[7 + i, j] = complex(K21[i, j])
                Kref[7 + i, 7 + j] = complex(K22[i, j])
    del T
    # relative to the largest entry of each block row/col pair of kinds: entries of
    # different units differ by orders of magnitude, so compare per 2x2 end block
    for idx in BLOCKS.values():
        q = [list(END_ORDER).index(i) for i in idx]
        blk = Kref[np.ix_(q, q)]
        got = K[0, 0][np.ix_(q, q)]
        # 6 halvings, each losing at most a few digits of cond(pivot) ~ 1e2: 1e-9 leaves margin
        assert np.allclose(got, blk, rtol=1e-9, atol=1e-9 * np.abs(blk).max())


def _pinned_det_pipefsi(p, V, w, Ls):
    """det of the rotational end stiffness (ry(0), ry(L)) of the x-z plane: zero at the
    pinned-pinned natural frequencies (u = 0 at both ends, M = 0)."""
    kmax = FlowKernel(p, V).max_wavenumber(abs(w) * 1.5 + 1)
    K, _ = flow_stiffness(p, V, np.array([w]), np.array([Ls]), kmax)
    r = [4, 11]   # ry at the two ends (end order: u theta zeta per end)
    return np.linalg.det(K[0, 0][np.ix_(r, r)])


def _euler_char_root(V, guess, ends="pinned", dps=30, EI=None, m=None, M=None):
    """Root of the Euler-Bernoulli characteristic determinant of the pipe with flow,
    EI w'''' + M V^2 w'' + 2 j omega M V w' - m omega^2 w = 0 (Paidoussis 1998, eq. (3.38))."""
    with mp.workdps(dps):
        EI, m, M, V, Lm = map(mp.mpf, (EI, m, M, V, L))

        def det(w):
            lam = _quartic_roots([EI, 0, M * V ** 2, 2j * w * M * V, -m * w ** 2],
                                  maxsteps=200, extraprec=60)
            e = [mp.exp(x * Lm) for x in lam]
            k = 2 if ends == "pinned" else 1
            return mp.det(mp.matrix([[1] * 4, [x ** k for x in lam], e,
                                     [x ** k * ei for x, ei in zip(lam, e)]]))
        return complex(mp.findroot(det, (mp.mpc(guess), mp.mpc(guess * 1.0001)),
                                   solver="secant"))


@pytest.mark.parametrize("u", [0.4 * math.pi, 0.85 * math.pi])
def test_euler_limit_against_characteristic_equation(u):
    """In the Euler-Bernoulli limit of the same coefficients (kGA -> inf, r = 0) the
    kernel's pinned-pinned first frequency equals the exact root to 1e-9."""
    p = _euler_props()
    V = _u_to_V(u)
    EI, m = p.EI.real, p.m
    M = p.rho_f * p.Af
    w0 = math.pi ** 2 / L ** 2 * math.sqrt(EI / m)
    ref = _euler_char_root(V, w0 * math.sqrt(1 - (u / math.pi) ** 2), EI=EI, m=m, M=M)
    from scipy.optimize import newton
    got = newton(lambda w: _pinned_det_pipefsi(p, V, w, L), ref.real * 1.001, tol=1e-14,
                 maxiter=100)
    assert abs(ref.imag) < 1e-12 * abs(ref)   # conservative: a real frequency
    # the solver's target accuracy ~1e-12 on a well-conditioned root; 1e-9 leaves margin
    assert abs(got - ref.real) <= 1e-9 * abs(ref)


def test_galerkin_gyroscopic_pinned_pipe():
    """Galerkin in sine modes (Paidoussis 1998, ch. 3), written here, against the
    kernel's Euler-Bernoulli limit: first two frequencies at u = pi/2."""
    p = _euler_props()
    EI, m, M = p.EI.real, p.m, p.rho_f * p.Af
    u = 0.5 * math.pi
    V = u / L * math.sqrt(EI / M)

    def galerkin(N):
        n = np.arange(1, N + 1)
        i, j = np.meshgrid(n, n, indexing="ij")
        with np.errstate(divide="ignore", invalid="ignore"):
            B = np.where((i + j) % 2 == 1, 4.0 * i * j / (j ** 2 - i ** 2), 0.0)
        K = np.diag((n * np.pi) ** 4 - u ** 2 * (n * np.pi) ** 2)
        G = 2 * math.sqrt(M / m) * u * B
        s = np.linalg.eigvals(np.block([[np.zeros((N, N)), np.eye(N)], [-K, -G]]))
        return np.sort(s.imag[s.imag > 0]) * math.sqrt(EI / m) / L ** 2
    g1, g2 = galerkin(80), galerkin(160)
    conv = np.abs(g2[:2] - g1[:2]) / g2[:2]
    from scipy.optimize import newton
    for k in range(2):
        got = newton(lambda w: _pinned_det_pipefsi(p, V, w, L), g2[k] * 1.001, tol=1e-14,
                     maxiter=100)
        # Galerkin's truncation error (the 80 -> 160 change, x 10) bounds the difference
        assert abs(got - g2[k]) <= 10 * conv[k] * g2[k] + 1e-9 * g2[k]
    assert conv.max() < 1e-5   # the reference itself is converged


# ---------------------------------------------------------------- solver
def test_modes_with_flow_fall_and_are_complex():
    """Full solver: frequencies fall with the flow, damping ratio 0 (conservative),
    and the shapes are complex (travelling): not one phase along the element."""
    EI, m, M = _beam()
    w0 = math.pi ** 2 / L ** 2 * math.sqrt(EI / m)
    f_prev = np.inf
    for u in (0.0, 0.5 * math.pi, 0.9 * math.pi):
        ds = natural_frequencies(_line(_u_to_V(u)), 1.3 * w0 / (2 * math.pi))
        assert ds.sizes["mode"] == 2                     # one per lateral plane
        f1 = float(ds.frequency.values[0])
        assert f1 < f_prev
        f_prev = f1
        assert np.max(np.abs(ds.damping_ratio.values)) < 1e-10
    from pipefsi.analysis import mode_shapes
    sh = mode_shapes(_line(_u_to_V(0.9 * math.pi)), ds.isel(mode=[0]), points_per_element=9)
    st = sh.state.values[0]                                # (station, component)
    w = st[:, 0] if np.abs(st[:, 0]).max() > np.abs(st[:, 1]).max() else st[:, 1]
    w = w[1:-1] / w[np.argmax(np.abs(w))]
    # at rest the shape is real up to one phase; with flow the phase varies along x
    assert np.max(np.abs(w.imag)) > 1e-3


def test_divergence_count_pinned_and_clamped():
    for ends, uc in (("pinned", math.pi), ("clamped", 2 * math.pi)):
        assert divergence_count(_line(_u_to_V(0.99 * uc), ends)) == 0
        # both lateral planes buckle at once (round pipe)
        assert divergence_count(_line(_u_to_V(1.01 * uc), ends)) == 2
    assert divergence_count(_line(0.0)) == 0


def test_coupled_mode_flutter_of_pinned_pipe_is_reported():
    """Beyond u = 2 pi the pinned-pinned pipe flutters (coupled-mode flutter,
    Paidoussis 1998, ch. 3): a growing mode (negative damping ratio) and its
    decaying twin, found because the contours do not mirror the lower half-plane."""
    m = _line(_u_to_V(2.1 * math.pi))
    ds = natural_frequencies(m, 0.3, max_damping_ratio=0.95)   # the pair at 0.1 Hz
    st = flow_stability(m, ds)
    z = ds.damping_ratio.values
    assert st["flutter"] and not st["stable"]
    assert st["divergence"] == 4
    # eigenvalues come in pairs omega, conj(omega) (real equations, gyroscopic)
    grow = np.sort(ds.omega.values[z < -1e-6].real)
    decay = np.sort(ds.omega.values[z > 1e-6].real)
    assert grow.size == 2 and np.allclose(grow, decay, rtol=1e-8)


# ---------------------------------------------------------------- model, file, errors
_FILE = """
[pipefsi]
format = 1
[fluid]
density = 1000.0
bulk_modulus = "2.2 GPa"
[materials.steel]
density = 7800.0
youngs_modulus = "200 GPa"
poisson_ratio = 0.3
[sections.d21]
inner_diameter = "21 mm"
wall_thickness = "2 mm"
material = "steel"
[[nodes]]
name = "A"
position = [0.0, 0.0, 0.0]
fixed = ["ux", "uy", "uz", "rz"]
fluid = "closed"
[[nodes]]
name = "B"
position = [0.0, 0.0, 20.0]
fixed = ["ux", "uy", "uz"]
fluid = "closed"
[[elements]]
type = "pipe"
name = "P"
from = "A"
to = "B"
section = "d21"
"""


def test_model_file_key_round_trip_and_path():
    m = loads(_FILE + 'mean_velocity = "8 m/s"\n')
    assert m.element("P").mean_velocity == 8.0 and has_mean_flow(m)
    m2 = loads(dumps(m))
    assert m2.element("P").mean_velocity == 8.0
    m3 = m.replace("elements.P.mean_velocity", 3.0)
    assert m3.element("P").mean_velocity == 3.0
    assert "mean_velocity" not in dumps(loads(_FILE))        # the default is not written
    assert not has_mean_flow(loads(_FILE))


def test_bad_flow_input_is_refused_clearly():
    with pytest.raises(ModelError, match="mean_velocity.*velocity"):
        loads(_FILE + 'mean_velocity = "8 kg"\n')
    free = _FILE.replace('fixed = ["ux", "uy", "uz"]', 'fixed = ["ux", "uy"]')
    loads(free + "mean_velocity = 8.0\n")        # B is the outlet: it may move (a free jet)
    with pytest.raises(ModelError, match=r"node 'B'.*enters the network here, with uz free"):
        loads(free + "mean_velocity = -8.0\n")   # the flow enters at B
    # a bend takes a mean flow (docs/flow.md#bends; tests/test_flow_bends.py)
    assert Bend("B1", "A", "B", SEC, center=(1.0, 0.0, 0.0), mean_velocity=2.0).mean_velocity == 2.0
    with pytest.warns(RangeWarning, match="usual range"):
        fast = loads(_FILE + "mean_velocity = 2000.0\n")
    with pytest.raises(ModelError, match="wave speed"):
        natural_frequencies(fast, 1.0)


def test_sweep_over_mean_velocity_tracks_divergence():
    from pipefsi.studies import sweep
    m = loads(_FILE)
    Vc = _u_to_V(math.pi)
    ds = sweep(m, {"elements.P.mean_velocity": [0.5 * Vc, 1.05 * Vc]}, analysis="modes",
               f_max=1.0, workers=1)
    assert list(ds["n_divergence"].values) == [0, 2]
    assert list(ds["n_modes"].values) == [4, 2]      # the first pair has left through 0 Hz


# ---------------------------------------------------------------- flows at line ends
def _tee(inflows):
    from pathlib import Path
    text = (Path(__file__).parents[1] / "examples" / "tee.toml").read_text()
    for node, q in inflows.items():
        text = text.replace(f'name = "{node}"\n', f'name = "{node}"\nmean_inflow = {q!r}\n', 1)
    return loads(text)


def test_flows_at_line_ends_are_balanced_through_a_tee():
    m = _tee({"IN": 2.0e-4, "OUT": -1.5e-4, "END": -0.5e-4})
    Af = math.pi / 4 * 0.022 ** 2
    # the head carries everything, the branch what END takes (through the orifice)
    for el, q in (("HEAD1", 2.0e-4), ("HEAD2", 1.5e-4), ("BR1", 0.5e-4), ("BR2", 0.5e-4)):
        assert m.mean_velocity(el) == pytest.approx(q / Af, rel=1e-12)
    assert has_mean_flow(m)
    assert loads(dumps(m)).mean_velocity("BR2") == pytest.approx(0.5e-4 / Af, rel=1e-12)


@pytest.mark.slow
def test_slow_flow_through_a_tee_shifts_its_modes_slightly():
    m = _tee({"IN": 2.0e-4, "OUT": -1.5e-4, "END": -0.5e-4})
    # a slow flow (0.5 m/s) changes the modes a little (the band and the damping
    # limit are kept small: the contour path over a whole band is the costly one)
    ds0 = natural_frequencies(_tee({}), 80.0, max_damping_ratio=0.1)
    ds1 = natural_frequencies(m, 80.0, max_damping_ratio=0.1)
    f0, f1 = ds0.frequency.values, ds1.frequency.values
    assert f0.size == f1.size and np.allclose(f1, f0, rtol=1e-2) and not np.allclose(f1, f0, rtol=1e-9)


def test_flows_at_line_ends_errors():
    with pytest.raises(ModelError, match="need to balance"):
        _tee({"IN": 2.0e-4, "OUT": -1.0e-4})
    with pytest.raises(ModelError, match="needs a line end"):
        _tee({"T": 2.0e-4, "OUT": -2.0e-4})
    with pytest.raises(ModelError, match="give one or the other"):
        loads(_FILE.replace('fluid = "closed"\n', 'fluid = "closed"\nmean_inflow = 1e-4\n', 1)
              .replace('fixed = ["ux", "uy", "uz"]\nfluid = "closed"\n',
                       'fixed = ["ux", "uy", "uz"]\nfluid = "closed"\nmean_inflow = -1e-4\n')
              + "mean_velocity = 1.0\n")


# ---------------------------------------------------------------- forced response
def test_frf_with_flow_is_not_reciprocal_and_resonates():
    """The gyroscopic terms make the line non-reciprocal (H_ab != H_ba, equal at rest),
    and the FRF (pivoted LU of the non-symmetric K) resonates at the natural frequency."""
    from pipefsi.analysis import frequency_response
    f = np.array([0.03, 0.07])
    for V, recip in ((0.0, True), (_u_to_V(0.5 * math.pi), False)):
        m = _line(V)
        hab = frequency_response(m, f, "A:my", "B:ry")["B:ry"].values
        hba = frequency_response(m, f, "B:my", "A:ry")["A:ry"].values
        assert np.allclose(hab, hba, rtol=1e-9) == recip
    m = _line(_u_to_V(0.5 * math.pi))
    f1 = float(natural_frequencies(m, 0.2).frequency.values[0])
    h = frequency_response(m, [0.5 * f1, f1 * (1 + 1e-7)], "A:my", "A:ry")["A:ry"].values
    assert abs(h[1]) > 1e4 * abs(h[0])


def test_wall_axial_force_with_flow_obeys_the_wall_law():
    """``n`` (the wall's axial force, not Fz + Af P with flow) satisfies
    uz' = N/EA - alpha P, checked by central differences of the computed uz."""
    from pipefsi.analysis import frequency_response
    m = _line(_u_to_V(0.7 * math.pi))
    p = line_properties(SEC, WATER)
    x, h = 7.0, 1e-3
    resp = [f"P@{x - h}:uz", f"P@{x + h}:uz", f"P@{x}:n", f"P@{x}:p"]
    ds = frequency_response(m, [20.0], "A:q", resp)
    duz = (ds[resp[1]].values - ds[resp[0]].values) / (2 * h)
    N = ds[resp[2]].values
    P = ds[resp[3]].values
    # central difference error (k h)^2 / 6 with k ~ omega / c ~ 0.1 /m: 1e-9; 1e-6 leaves margin
    assert np.allclose(duz, (N / p.EA - p.alpha * P), rtol=1e-6)


def test_frequency_sensitivity_to_mean_velocity():
    """d f1 / dV from the left and right null vectors of the non-symmetric K against a
    central difference of re-solved frequencies."""
    from pipefsi.studies import sensitivities
    V, dV = _u_to_V(0.6 * math.pi), 1e-3
    m = _line(V)
    ds = natural_frequencies(m, 0.2)
    s = sensitivities(m, ds, ["elements.P.mean_velocity"])
    fp = natural_frequencies(_line(V + dV), 0.2).frequency.values[0]
    fm = natural_frequencies(_line(V - dV), 0.2).frequency.values[0]
    fd = (fp - fm) / (2 * dV)
    # central difference error ~ f''' dV^2 / 6 and the solver's 1e-12 / dV: both < 1e-6
    assert s["dfrequency"].values[0, 0] == pytest.approx(fd, rel=1e-5)
    assert fd < 0                     # the flow softens the line


def test_transient_refuses_a_diverged_line():
    from pipefsi.timedomain import transient
    with pytest.raises(ModelError, match="diverges"):
        transient(_line(_u_to_V(1.2 * math.pi)), "A:my", "step", "A:ry", 10.0)


def _cantilever_root(V, guess):
    """Euler-Bernoulli cantilever discharging fluid (Gregory & Paidoussis 1966): w = dw/dx = 0
    at the clamped inlet, no moment and no wall shear at the free outlet; the root near ``guess``."""
    EI, m, M = _beam()
    with mp.workdps(25):
        EI, m, M, V, Lm = map(mp.mpf, (EI, m, M, V, L))

        def det(w):
            lam = _quartic_roots([EI, 0, M * V ** 2, 2j * w * M * V, -m * w ** 2],
                                 maxsteps=200, extraprec=60)
            e = [mp.exp(x * Lm) for x in lam]
            return mp.det(mp.matrix([[1] * 4, list(lam), [x ** 2 * ei for x, ei in zip(lam, e)],
                                     [x ** 3 * ei for x, ei in zip(lam, e)]]))
        g = mp.mpc(guess)
        return complex(mp.findroot(det, (g, g * (1 + 1e-4)), solver="secant"))


def test_cantilever_discharging_fluid_flutters():
    """A free outlet (the jet takes its momentum flux away): at u = 7 the second mode of
    the cantilever grows (Gregory & Paidoussis 1966), as the exact Euler-Bernoulli root."""
    V = _u_to_V(7.0)
    m = Model(WATER, [Node("A", (0, 0, 0), fixed="all", fluid="closed"),
                      Node("B", (0, 0, L), fluid="open")],
              [Pipe("P", "A", "B", SEC, mean_velocity=V)])
    ds = natural_frequencies(m, 0.4, max_damping_ratio=0.2)   # mode 1 is damped beyond 0.5
    w = ds.omega.values
    assert w.size == 2 and np.allclose(w[0], w[1], rtol=1e-9)   # both planes
    ref = _cantilever_root(V, w[0])
    assert ref.imag < 0 and ds.damping_ratio.values[0] < 0
    # shear and rotary inertia shift mode 2 by ~1.3e-5 relative (the verify case's bound);
    # the complex root near the flutter crossing amplifies it a little: 1e-4
    assert abs(w[0] - ref) <= 1e-4 * abs(ref)
    st = flow_stability(m, ds)
    assert st["flutter"] == [0, 1] and st["divergence"] is None   # no static count at a free jet


def test_flow_kernel_uses_the_viscoelastic_wall_at_each_frequency():
    """A causal (Prony) wall: the flow equations at V = 0 are the straight pipe's at
    every (complex) frequency, so the moduli E(j omega) enter the flow kernel too."""
    from pipefsi.viscoelastic import Prony
    E0 = 2.0e9
    mat = Material(1200.0, E0, 0.35, shear_modulus=0.5e9,
                   viscoelastic=Prony([3e8, 2e8], [1e-3, 1e-2]), name="pe")
    p = line_properties(Section(0.02, mat, wall_thickness=0.003), WATER)
    assert p.frequency_dependent
    w = np.array([5.0, 300.0, 2000.0 + 300j])
    A0, A1 = system_matrix(p, w), flow_system_matrix(p, 0.0, w)
    assert np.max(np.abs(A1 - A0)) <= 1e-15 * np.max(np.abs(A0))
    # and with flow the moduli still vary with the frequency
    Af = flow_system_matrix(p, 5.0, w)
    rel = flow_system_matrix(dataclasses.replace(p, wall_factor=None), 5.0, w)
    assert not np.allclose(Af, rel, rtol=1e-6)
