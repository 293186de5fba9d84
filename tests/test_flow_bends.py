"""Bends with mean flow (docs/flow.md#bends).

The independent reference is a polygon of straight pipes with flow, each
with the effective tension ``rho_f Af V^2`` of the bend's membrane steady
state: the straight flow kernel (verified against Païdoussis's closed forms
in tests/test_flow.py) and the node rules, no code of the bend's flow
terms.  Its Richardson limit is the curved line, except for one term that
its corner nodes leave out (the Poisson-Bernoulli term of the bend, which
vanishes with a Poisson ratio of 0).  Besides: the published absence of
divergence of a clamped-clamped curved pipe (Païdoussis 1998, sec. 6.4),
the at-rest limit of the flow kernel, symmetry under reversal of the flow,
real eigenvalues of the undamped gyroscopic bend, and the model checks.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from pipefsi import ModelError
from pipefsi.analysis import divergence_count, natural_frequencies
from pipefsi.elements.flow import flow_system_matrix, momentum_flux_rows
from pipefsi.elements.line import BendKernel, FlowKernel, line_kernel
from pipefsi.elements.straight import BLOCKS, line_properties
from pipefsi.errors import SteadyStateWarning
from pipefsi.io.modelfile import loads
from pipefsi.model import Bend, Model, Node, Orifice, Pipe
from pipefsi.verify import flow as F

R = F.BEND_RADIUS
V = F.BEND_VELOCITY


def test_flow_kernel_of_a_bend_at_rest_is_the_bend_kernel():
    """At V = 0 the bend's flow path (general condensation, non-symmetric forms)
    gives the end stiffness of the bend at rest (symmetric, Hamiltonian forms)."""
    props = line_properties(F.SECTION, F.WATER)
    kappa = 1.0 / R
    kf = FlowKernel(props, 0.0, curvature=kappa)
    kb = BendKernel(props, kappa)
    w = np.array([3.0, 40.0 + 2.0j, 900.0 - 5.0j])
    kmax = max(kb.max_wavenumber(1000.0), kf.max_wavenumber(1000.0))
    lengths = np.array([0.05, 1.3, 7.0])
    Kf = kf.stiffness(w, lengths, kmax, dense=False)[0]
    Kb = kb.stiffness(w, lengths, kmax, dense=False)[0]
    assert kf.nonzeros[0].size == kb.nonzeros[0].size
    # the two condensations round differently; entries span many decades, so each is
    # compared with the largest of its row and column (the balanced scale)
    rows, cols = kb.nonzeros
    K = np.zeros(Kb.shape[:2] + (14, 14), complex)
    K[:, :, rows, cols] = Kb
    Rw = np.abs(K).max(axis=3)
    scale = np.sqrt(Rw[:, :, rows] * Rw[:, :, cols])
    assert np.max(np.abs(Kf - Kb) / scale) < 1e-10


def test_bend_flow_matrix_reduces_to_the_bend_at_rest_and_to_the_tensioned_line():
    """``A`` of a bend with flow: at V = 0 the bend's ``A``; at kappa -> 0 the straight
    line with flow whose effective tension is rho_f Af V^2 (the membrane state)."""
    from pipefsi.elements.bend import bend_system_matrix
    props = line_properties(F.SECTION, F.WATER)
    w = np.array([2.0, 300.0 + 1.0j])
    A0 = flow_system_matrix(props, 0.0, w, curvature=0.5)
    assert np.allclose(A0, bend_system_matrix(props, 0.5, w), rtol=1e-14, atol=0.0)
    gamma = F.WATER.density * F.SECTION.fluid_area * V ** 2
    As = flow_system_matrix(props, V, w, tension=gamma)
    d1, d2 = (flow_system_matrix(props, V, w, curvature=kappa) - As for kappa in (1e-3, 1e-4))
    # every added term is linear in kappa (so they vanish with it); rounding of the
    # subtraction is ~1e-16 of the entries of A, which reach ~1e12 (rho_f V^2 / Ke ...)
    scale = np.abs(As).max(axis=2, keepdims=True)
    assert np.max(np.abs(d1 / 1e-3 - d2 / 1e-4) / scale) < 1e-10
    assert np.count_nonzero(d1) > 0
    with pytest.raises(ValueError, match="no given static tension"):
        flow_system_matrix(props, V, w, curvature=0.5, tension=1.0)
    with pytest.raises(ValueError, match="static effective tension in a bend"):
        line_kernel(props, 0.5, V, 1.0)


@pytest.mark.parametrize("lossy", [False, True], ids=["elastic", "lossy wall, viscous water"])
def test_bend_flow_matrix_equals_the_balances_solved_one_by_one(lossy):
    """``A(omega)`` of a bend with flow against tests/oracles/bend_flow.py, which
    writes the balances of wall and liquid one at a time (with the steady wall
    tension and a static pressure of 3 bar kept) and solves the 20 x 20 system.

    Compared as ``D^-1 A D`` (the state scales of a 1 m piece, entries of order
    ``|lambda|``) against its largest entry: the oracle's solve leaves rounding of
    ~4e-16 there.  The Poisson-Bernoulli entries (P, Fx) and (P, ux) take part:
    with the term's sign flipped the difference is ~3e-6."""
    import dataclasses
    from oracles.bend_flow import bend_flow_matrix
    from pipefsi.elements.bend import state_scales
    from pipefsi.elements.straight import womersley_density
    from pipefsi.materials import Fluid
    sec, fluid = F.SECTION, F.WATER
    if lossy:
        sec = dataclasses.replace(sec, material=dataclasses.replace(sec.material, loss_factor=0.02))
        fluid = Fluid(density=1000.0, bulk_modulus=2.2e9, viscosity=1e-3)
    props = line_properties(sec, fluid)
    d = state_scales(props, 1.0)
    for w in (2 * np.pi * 7.3 * (1 + 0.05j), 2 * np.pi * 131.0 * (1 - 0.2j), 0.9 + 3.1j):
        rho_v = complex(womersley_density(props, np.array([w]))[0])
        ref = bend_flow_matrix(props, V, w, 0.5, p0=3e5, rho_v=rho_v) * d[None, :] / d[:, None]
        got = flow_system_matrix(props, V, np.array([w]), curvature=0.5)[0] * d[None, :] / d[:, None]
        assert np.max(np.abs(got - ref)) < 1e-13 * np.max(np.abs(ref))


def test_momentum_flux_of_a_bend_follows_the_deformed_tangent():
    """``J_x = beta (j omega ux + V e_x . d(u_global)/ds)``: the momentum flux follows
    the derivative of the wall's displacement in the global frame.  The reference
    differentiates the global displacement numerically along the arc (field
    matrices of the bend, frames turning with ``ry_rotation``); it does not use
    the code's ``ux' + kappa uz``."""
    from pipefsi.elements.bend import ry_rotation
    props = line_properties(F.SECTION, F.WATER)
    kappa, w = 0.5, np.array([5.0 + 0.1j])
    kern = FlowKernel(props, V, curvature=kappa)
    rng = np.random.default_rng(3)
    S0 = rng.standard_normal(14) + 1j * rng.standard_normal(14)
    h = 1e-3                                                 # m; the waves here are ~1 m long

    def u_global(s):
        S = S0 if s == 0.0 else kern.field_matrix(w, s)[0] @ S0
        return ry_rotation(kappa * s) @ S[:3]
    du = (-3.0 * u_global(0.0) + 4.0 * u_global(h) - u_global(2 * h)) / (2 * h)   # O(h^2)
    beta = F.WATER.density * F.SECTION.fluid_area * V
    ref = beta * (1j * w[0] * S0[0] + V * du[0])
    J = momentum_flux_rows(props, V, w, curvature=kappa)[0, 0] @ S0
    # the one-sided difference is second order: measured 1.1e-5 at h = 1e-2 m, 1.1e-7 at
    # 1e-3 m (then the rounding of the field matrices); leaving out kappa uz errs by 0.73
    assert abs(J - ref) < 1e-5 * abs(ref)


@pytest.mark.parametrize("section, tol_p", [(F.poisson_free_section(), 2e-6), (F.SECTION, 1e-4)],
                         ids=["nu=0", "nu=0.3"])
def test_quarter_bend_is_the_limit_of_straight_pipes(section, tol_p):
    """In-plane responses at the middle of a clamped quarter bend with flow
    against the Richardson limit of polygons of 64 and 128 straight pipes.

    Tolerances: the limit's own error is ~3e-7 (its change from the limit of
    32 and 64 pieces), the flow changes these responses by 3.7e-4 to 4e-2, so
    2e-6 is below 1 % of the smallest effect.  With nu = 0.3 the pressure
    differs by the Poisson-Bernoulli term ``rho_f V^2 (alpha/Af) kappa Qx``
    that the polygon's corners leave out (they keep one pressure): measured
    2.1e-5, and absent with nu = 0, where 2e-6 holds for the pressure too.
    """
    Hb = F.arc_responses(F.arc_flow_model(V, section=section))
    H0 = F.arc_responses(F.arc_flow_model(0.0, section=section))
    lim = F.polygon_limit(V, section)
    err = np.max(np.abs(Hb / lim[1] - 1.0), axis=1)          # ux, uy, rz, p
    effect = np.max(np.abs(Hb / H0 - 1.0), axis=1)
    assert np.all(effect > 3e-4)                            # the flow changes every response
    assert np.all(err[:3] < 2e-6), err
    assert err[3] < tol_p, err
    # the polygons converge: the two extrapolations approach each other
    assert np.max(np.abs(lim[0] / lim[1] - 1.0)) < 2e-5


def test_the_polygons_pressure_residual_is_the_poisson_bernoulli_term(monkeypatch):
    """Without the Poisson-Bernoulli term (the polygon's corners leave it out) the
    bend meets the polygons' pressure at nu = 0.3 as at nu = 0 (2e-6, the
    tolerance of the test above): the 2.1e-5 residual is that term alone."""
    import pipefsi.elements.flow as flow
    from pipefsi.elements.bend import add_curvature
    lim = F.polygon_limit(V, F.SECTION)
    full = np.max(np.abs(F.arc_responses(F.arc_flow_model(V, section=F.SECTION))[3] / lim[1, 3] - 1))
    assert 1e-5 < full < 1e-4             # the term is there, at its order rho V^2 alpha kappa
    monkeypatch.setattr(flow, "_bend_flow_terms", lambda A, p, V, w, kappa: add_curvature(A, kappa))
    Hb = F.arc_responses(F.arc_flow_model(V, section=F.SECTION))
    assert np.max(np.abs(Hb / lim[1] - 1.0)) < 2e-6


def test_clamped_semicircle_with_flow_does_not_diverge():
    """Païdoussis (1998), sec. 6.4 (Misra, Païdoussis & Van 1988): with the steady
    combined force of the turning flow taken into account a clamped-clamped
    curved pipe does not lose stability, while the straight line of the same
    length diverges at u = 2 pi (count 2: both planes)."""
    Rs = F.SEMICIRCLE_RADIUS
    k = 1.0 / F.u_factor(length=math.pi * Rs)
    assert divergence_count(F.arc_flow_model(2.5 * math.pi * k, math.pi, Rs)) == 0
    assert divergence_count(F.flow_line_model(2.5 * math.pi * k, "clamped",
                                              length=math.pi * Rs)) == 2


def test_undamped_bend_with_flow_has_real_modes_complex_shapes_and_reversal_symmetry():
    """Gyroscopic and conservative: real eigenvalues (damping ratio ~ rounding),
    complex shapes; the semicircle is symmetric, so reversing the flow leaves
    its frequencies unchanged."""
    Rs = F.SEMICIRCLE_RADIUS
    k = 1.0 / F.u_factor(length=math.pi * Rs)
    m = F.arc_flow_model(1.5 * math.pi * k, math.pi, Rs)
    ds = natural_frequencies(m, 2.0)
    assert ds.frequency.size >= 3
    assert np.max(np.abs(ds.damping_ratio.values)) < 1e-9   # rounding of the complex roots
    def imag_share(d):
        S = d.node_state.sel(node="C").values               # (mode, 14)
        S = S / S[np.arange(S.shape[0]), np.argmax(np.abs(S), axis=1)][:, None]
        return np.max(np.abs(S.imag), axis=1)

    # travelling-wave shapes: complex with flow (2e-4 to 0.6 of the largest entry here),
    # real to rounding at rest
    assert np.all(imag_share(ds) > 1e-5)
    assert np.all(imag_share(natural_frequencies(F.arc_flow_model(0.0, math.pi, Rs), 2.0)) < 1e-10)
    back = natural_frequencies(F.arc_flow_model(-1.5 * math.pi * k, math.pi, Rs), 2.0)
    assert back.frequency.size == ds.frequency.size
    # root refinement to ~1e-12; 1e-9 leaves room for the contour's conditioning
    assert np.allclose(back.frequency.values, ds.frequency.values, rtol=1e-9, atol=0.0)


def _quarter(V_bend, V_pipe, tension=0.0, fix_corner=()):
    """A straight pipe along +y from A into B0, then a quarter bend B0 -> B1."""
    nodes = [Node("A", (R, -1.0, 0.0), fixed=F.CLAMPED, fluid="closed"),
             Node("B0", (R, 0.0, 0.0), fixed=fix_corner),
             Node("B1", (0.0, R, 0.0), fixed=F.CLAMPED, fluid="closed")]
    els = [Pipe("P", "A", "B0", F.SECTION, mean_velocity=V_pipe, mean_tension=tension),
           Bend("B", "B0", "B1", F.SECTION, center=(0.0, 0.0, 0.0), mean_velocity=V_bend)]
    return Model(F.WATER, nodes, els)


def test_steady_state_of_the_bend_is_checked_at_its_nodes():
    gamma = F.WATER.density * F.SECTION.fluid_area * V ** 2
    with pytest.warns(SteadyStateWarning, match=r"node 'B0'.*unbalanced.*"
                      rf"mean_tension = {gamma:.6g} N on 'P'"):
        _quarter(V, V)                      # the straight pipe carries no tension
    with warnings.catch_warnings():
        warnings.simplefilter("error", SteadyStateWarning)
        _quarter(V, V, tension=float(f"{gamma:.4g}"))   # typed to 4 digits: within 0.1 %
    with warnings.catch_warnings():
        warnings.simplefilter("error", SteadyStateWarning)
        _quarter(V, V, tension=gamma)       # its effective tension is rho_f Af V^2
        _quarter(V, V, fix_corner=("ux", "uy", "uz"))   # the corner's support takes the thrust
        _quarter(0.0, 0.0)                  # no flow
    # below atmospheric pressure the thrust is |p| Af + rho_f Af V^2 (p Af + ... < 0 here)
    Af, Vv = F.SECTION.fluid_area, 5.0
    p_vac = -2.0 * F.WATER.density * Vv ** 2                 # -0.5 bar
    gamma_v = F.WATER.density * Af * Vv ** 2
    assert p_vac * Af + gamma_v < 0
    nodes_v = [Node("A", (R, -1.0, 0.0), fixed=F.CLAMPED, fluid="closed"), Node("B0", (R, 0.0, 0.0)),
               Node("B1", (0.0, R, 0.0), fixed=F.CLAMPED, fluid="closed")]

    def vacuum(tension):
        return Model(F.WATER, nodes_v, [
            Pipe("P", "A", "B0", F.SECTION, mean_velocity=Vv, mean_pressure=p_vac,
                 mean_tension=tension, axial_restraint="sliding"),
            Bend("B", "B0", "B1", F.SECTION, center=(0.0, 0.0, 0.0), mean_velocity=Vv,
                 mean_pressure=p_vac)])
    with warnings.catch_warnings():
        warnings.simplefilter("error", SteadyStateWarning)
        m = vacuum(gamma_v + p_vac * Af)        # T_e = T - p Af = gamma: balanced
        assert abs(m.steady_combined_force("P")) < 1e-12 * gamma_v
    with pytest.warns(SteadyStateWarning, match="node 'B0'"):
        vacuum(0.0)
    # a support that holds only the direction of the unbalanced force takes it: the
    # pipe runs along y into B0, so its combined force acts along y there
    with warnings.catch_warnings():
        warnings.simplefilter("error", SteadyStateWarning)
        _quarter(V, V, fix_corner=("uy",))
    with pytest.warns(SteadyStateWarning, match="along the free uy"):
        _quarter(V, V, fix_corner=("ux", "uz"))
    # a bend discharging at a free line end: the jet would bend it in the steady state
    nodes = [Node("A", (R, 0.0, 0.0), fixed=F.CLAMPED, fluid="closed"),
             Node("B", (0.0, R, 0.0), fluid="open")]
    with pytest.raises(ModelError, match=r"node 'B'.*out of the network here"):
        Model(F.WATER, nodes, [Bend("B1", "A", "B", F.SECTION, center=(0, 0, 0),
                                    mean_velocity=V)])
    # through an orifice at the bend's end (one rigid body with the next node): the
    # orifice's far side is a free line end, so the flow leaves the network there
    nodes_o = [Node("A", (R, 0.0, 0.0), fixed=F.CLAMPED, fluid="closed"), Node("B", (0.0, R, 0.0)),
               Node("D", (0.0, R, 0.0), fluid="open")]
    with pytest.raises(ModelError, match=r"node 'B' \(with D, joined by an orifice\).*out of"):
        Model(F.WATER, nodes_o, [Bend("B1", "A", "B", F.SECTION, center=(0, 0, 0), mean_velocity=V),
                                 Orifice("O", "B", "D", resistance=1e6)])
    # ... and the balance is taken over both sides of the orifice
    nodes_o2 = nodes_o[:2] + [Node("D", (0.0, R, 0.0)),
                              Node("E", (-1.0, R, 0.0), fixed=F.CLAMPED, fluid="closed")]
    pipe_e = lambda T: Pipe("P", "D", "E", F.SECTION, mean_velocity=V, mean_tension=T)
    with pytest.warns(SteadyStateWarning, match=r"node 'B' \(with D"):
        Model(F.WATER, nodes_o2, [Bend("B1", "A", "B", F.SECTION, center=(0, 0, 0), mean_velocity=V),
                                  Orifice("O", "B", "D", resistance=1e6), pipe_e(0.0)])
    with warnings.catch_warnings():
        warnings.simplefilter("error", SteadyStateWarning)
        Model(F.WATER, nodes_o2, [Bend("B1", "A", "B", F.SECTION, center=(0, 0, 0), mean_velocity=V),
                                  Orifice("O", "B", "D", resistance=1e6), pipe_e(gamma)])
    with pytest.raises(ModelError, match="'mean_tension' is not supported on a bend"):
        Bend("B1", "A", "B", F.SECTION, center=(0, 0, 0), mean_velocity=V, mean_tension=1.0)


def test_steady_balance_takes_each_line_along_its_own_direction_once_per_node():
    """Two collinear pipes through a node, each with the combined force -rho_f Af V^2,
    cancel (each pulls along its own outward tangent), and a bend leaving the node
    adds nothing: no warning.  A node where two bends meet a straight branch warns
    once, naming both bends."""
    clamp = dict(fixed=F.CLAMPED, fluid="closed")
    nodes = [Node("W", (-1.0, 0.0, 0.0), **clamp), Node("C", (0.0, 0.0, 0.0)),
             Node("E", (1.0, 0.0, 0.0), **clamp), Node("D", (R, R, 0.0), **clamp)]
    els = [Pipe("P1", "W", "C", F.SECTION, mean_velocity=V),
           Pipe("P2", "C", "E", F.SECTION, mean_velocity=V),
           Bend("B", "C", "D", F.SECTION, center=(0.0, R, 0.0), mean_velocity=V)]
    with warnings.catch_warnings():
        warnings.simplefilter("error", SteadyStateWarning)
        m = Model(F.WATER, nodes, els)
    assert m.steady_combined_force("P1") < 0.0 and m.steady_combined_force("B") == 0.0
    nodes = [Node("A", (R, 0.0, 0.0), **clamp), Node("C", (0.0, R, 0.0)),
             Node("D", (-R, 0.0, 0.0), **clamp), Node("T", (0.0, 2 * R, 0.0), **clamp)]
    els = [Bend("B1", "A", "C", F.SECTION, center=(0.0, 0.0, 0.0), mean_velocity=V),
           Bend("B2", "C", "D", F.SECTION, center=(0.0, 0.0, 0.0), mean_velocity=V),
           Pipe("P", "C", "T", F.SECTION, mean_velocity=V)]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        Model(F.WATER, nodes, els)
    steady = [w for w in caught if issubclass(w.category, SteadyStateWarning)]
    assert len(steady) == 1 and "bends 'B1', 'B2' are" in str(steady[0].message)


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
position = [2.0, 0.0, 0.0]
fixed = "all"
fluid = "closed"
[[nodes]]
name = "C"
position = [1.4142135623730951, 1.4142135623730951, 0.0]
[[nodes]]
name = "B"
position = [0.0, 2.0, 0.0]
fixed = "all"
fluid = "closed"
[[elements]]
type = "bend"
name = "B1"
from = "A"
to = "C"
section = "d21"
center = [0.0, 0.0, 0.0]
mean_velocity = "20 m/s"
[[elements]]
type = "bend"
name = "B2"
from = "C"
to = "B"
section = "d21"
center = [0.0, 0.0, 0.0]
mean_velocity = "20 m/s"
"""


def test_bend_with_flow_from_the_model_file_and_the_command_line(tmp_path):
    m = loads(_FILE)
    assert m.mean_velocity("B1") == 20.0 and m.steady_combined_force("B1") == 0.0
    ref = F.arc_responses(F.arc_flow_model(V))
    from pipefsi.analysis import frequency_response
    ds = frequency_response(m, np.array(F.BEND_FREQUENCIES), excite="C:fx",
                            respond=list(F.ARC_RESPONSES))
    got = np.array([ds[k].values for k in F.ARC_RESPONSES])
    assert np.allclose(got, ref, rtol=1e-12, atol=0.0)       # the same model, two routes
    path = tmp_path / "bend.toml"
    path.write_text(_FILE)
    from pipefsi.cli import main
    assert main(["modes", str(path), "--fmax", "3", "-o", str(tmp_path / "modes.json")]) == 0
    assert (tmp_path / "modes.json").stat().st_size > 0


def test_mean_inflows_flow_through_a_bend():
    """Flows given at the line ends now pass through bends (they were refused)."""
    text = _FILE.replace('mean_velocity = "20 m/s"\n', "")
    q = 20.0 * F.SECTION.fluid_area
    text = text.replace('name = "A"\n', f'name = "A"\nmean_inflow = {q!r}\n', 1)
    text = text.replace('name = "B"\n', f'name = "B"\nmean_inflow = {-q!r}\n', 1)
    m = loads(text)
    assert m.mean_velocity("B1") == pytest.approx(20.0, rel=1e-12)
    assert m.mean_velocity("B2") == pytest.approx(20.0, rel=1e-12)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_sweep_reissues_its_points_warnings_once(workers):
    """Worker processes do not show warnings: the sweep issues each kind once in the
    caller's process, naming the point, and counts the other points that gave it."""
    from pipefsi.studies import sweep
    m = _quarter(V, V, tension=0.0, fix_corner=("ux", "uy", "uz"))   # balanced: no warning
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sweep(m, {"nodes.B0.springs.ux": [1e4, 2e4, 3e4]}, analysis="frf",
              frequencies=[0.5, 1.0, 2.0], excite="B0:fz", respond=["B0:uz"], workers=workers)
    assert not [w for w in caught if issubclass(w.category, SteadyStateWarning)]
    with pytest.warns(SteadyStateWarning):
        free = _quarter(V, V)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sweep(free, {"elements.B.mean_velocity": [5.0, 10.0, 15.0]}, analysis="frf",
              frequencies=[0.5, 1.0, 2.0], excite="B0:fz", respond=["B0:uz"], workers=workers)
    msgs = [str(w.message) for w in caught if issubclass(w.category, SteadyStateWarning)]
    assert sum(m.startswith("sweep point elements.B.mean_velocity = ") for m in msgs) == 1
    assert any("2 more points gave a SteadyStateWarning" in m for m in msgs)
