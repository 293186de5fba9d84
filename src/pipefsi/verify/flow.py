"""Verification of mean flow (docs/flow.md): references and cases.

Rows of ``pipefsi verify`` (registered in :mod:`pipefsi.verify.cases`):

* ``flow_divergence`` -- pinned-pinned and clamped-clamped pipes lose
  stability by divergence at ``u = V L sqrt(rho_f Af / EI) = pi`` and
  ``2 pi`` (Païdoussis 1998, vol. 1, ch. 3): the critical ``u`` found by
  bisection on :func:`pipefsi.analysis.divergence_count`;
* ``flow_frequencies`` -- the fall of the first frequencies with ``u``
  against the exact Euler-Bernoulli characteristic equation (roots of
  ``EI l^4 + M V^2 l^2 + 2 j omega M V l - m omega^2 = 0``, the 4x4 end
  determinant solved with mpmath at 30 digits) and against a Galerkin
  solution of the gyroscopic system in the sine modes of the pinned-pinned
  beam (Païdoussis 1998, ch. 3), with zero damping ratio;
* ``flow_pressurisation`` -- the static mean pressure and wall tension
  (docs/flow.md#pressurisation-and-tension): the pinned-pinned divergence
  velocity ``u_c^2 = pi^2 - Pi (1 - 2 nu delta) + Gamma`` (Païdoussis 1998,
  eqs. (3.37)-(3.38) in dimensionless form, ``Pi = p Af L^2 / EI``,
  ``Gamma = T L^2 / EI``), the frequencies of the pinned-pinned beam under
  axial tension or compression, ``omega_n = (n pi/L)^2 sqrt(EI/m)
  sqrt(1 + T L^2 / (n^2 pi^2 EI))``, Euler buckling at ``T = -pi^2 EI/L^2``,
  and flow with pressure against the exact Euler-Bernoulli characteristic
  equation;
* ``flow_convection`` -- the acoustic modes of a closed-closed liquid column
  with mean flow, ``f_n = n c (1 - M^2) / (2 L)`` (Mach number ``M = V/c``;
  Munjal, *Acoustics of Ducts and Mufflers*, 2nd ed., 2014, sec. 2.2).

The line: slender water-filled steel pipe (OD 25 mm, wall 2 mm, 20 m):
shear and rotary inertia shift its frequencies from the Euler-Bernoulli
values by ``c_T ~ (n pi r_g / L)^2 (1 + E/(kappa G)) / 2 ~ 5e-6`` relative
at ``n = 1`` (``r_g`` the radius of gyration), which sets the tolerances.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..materials import Fluid, Material, Section
from ..model import Bend, Model, Node, Pipe

__all__ = ["flow_line_model", "euler_flow_frequency", "galerkin_pinned_frequencies",
           "cantilever_model", "euler_cantilever_root", "cantilever_flutter_u", "cantilever_rows",
           "divergence_rows", "frequency_rows", "convection_rows", "u_factor",
           "pressurisation_rows", "pressurised_critical_u", "tensioned_beam_frequency",
           "PRESSURE_LOADS", "arc_flow_model", "polygon_flow_model", "polygon_limit",
           "poisson_free_section", "bend_rows", "bend_polygon_rows", "semicircle_rows",
           "arc_responses", "ARC_RESPONSES", "CLAMPED", "BEND_RADIUS", "BEND_VELOCITY",
           "BEND_FREQUENCIES", "POLYGON_PIECES", "SEMICIRCLE_RADIUS", "plot_bend"]

STEEL = Material(density=7800.0, youngs_modulus=2.0e11, poisson_ratio=0.3, name="steel")
WATER = Fluid(density=1000.0, bulk_modulus=2.2e9)
SECTION = Section(inner_diameter=0.021, wall_thickness=0.002, material=STEEL, name="d21")
LENGTH = 20.0

#: restraints at A (the inlet, which holds its translations: docs/flow.md#ends) and B
_FIXED = {"pinned": (("ux", "uy", "uz", "rz"), ("ux", "uy", "uz")),
          "clamped": (("ux", "uy", "uz", "rx", "ry", "rz"), ("ux", "uy", "uz", "rx", "ry"))}


def flow_line_model(V: float, ends: str = "pinned", section: Section = SECTION,
                    length: float = LENGTH, fluid: Fluid = WATER, *, mean_pressure: float = 0.0,
                    mean_tension: float = 0.0, axial_restraint: str | None = None) -> Model:
    """A straight line along z with mean velocity ``V`` [m/s], both ends ``ends``,
    optionally with a static mean pressure [Pa] and wall tension [N] (:class:`Pipe`)."""
    fa, fb = _FIXED[ends]
    nodes = [Node("A", (0.0, 0.0, 0.0), fixed=fa, fluid="closed"),
             Node("B", (0.0, 0.0, length), fixed=fb, fluid="closed")]
    pipe = Pipe("P", "A", "B", section, mean_velocity=V, mean_pressure=mean_pressure,
                mean_tension=mean_tension, axial_restraint=axial_restraint)
    return Model(fluid, nodes, [pipe], name=f"{ends} line, V = {V:g} m/s")


def _beam(section: Section = SECTION, fluid: Fluid = WATER):
    """``EI, m, M`` [N m^2, kg/m, kg/m] from the inputs (thin-wall-free formulas)."""
    ro = 0.5 * section.inner_diameter + section.thickness
    ri = 0.5 * section.inner_diameter
    EI = section.material.youngs_modulus * math.pi / 4 * (ro ** 4 - ri ** 4)
    M = fluid.density * math.pi * ri ** 2
    m = section.material.density * math.pi * (ro ** 2 - ri ** 2) + M
    return EI, m, M


def u_factor(section: Section = SECTION, length: float = LENGTH, fluid: Fluid = WATER) -> float:
    """``V -> u = V L sqrt(M / EI)`` factor [s/m]."""
    EI, _, M = _beam(section, fluid)
    return length * math.sqrt(M / EI)


def _timoshenko_bound(beta_l: float, section: Section = SECTION, length: float = LENGTH) -> float:
    """Relative shear + rotary-inertia shift of a beam mode of wavenumber ``beta_l / L``,
    ``(beta_l r_g / L)^2 (1 + E/(kappa G)) / 2`` (``beta_l = n pi`` pinned-pinned,
    4.730, 7.853 clamped-clamped)."""
    ro = 0.5 * section.inner_diameter + section.thickness
    ri = 0.5 * section.inner_diameter
    rg2 = (ro ** 2 + ri ** 2) / 4
    mat = section.material
    E_kG = mat.youngs_modulus / (section.kappa * mat.shear)
    return 0.5 * beta_l ** 2 * rg2 / length ** 2 * (1 + E_kG)


def _quartic_roots(coeffs, **kw):
    """``mpmath.polyroots`` of descending ``coeffs`` (mpmath 1.4 deprecates the
    order that 1.3, the oldest supported, needs)."""
    import warnings

    import mpmath as mp
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return mp.polyroots(coeffs, **kw)


def euler_flow_frequency(V: float, ends: str, guess: float, section: Section = SECTION,
                         length: float = LENGTH, fluid: Fluid = WATER, dps: int = 30, *,
                         tension: float = 0.0) -> complex:
    """Exact Euler-Bernoulli eigenfrequency [rad/s] of a pipe with flow, near ``guess``.

    ``w = sum c_k exp(l_k x)`` with ``l_k`` the roots of
    ``EI l^4 + (M V^2 - T_e) l^2 + 2 j omega M V l - m omega^2 = 0`` (Païdoussis
    1998, eq. (3.38) with ``exp(j omega t)``, without gravity; ``T_e`` =
    ``tension`` [N] the static effective tension ``T - p A (1 - 2 nu delta)``);
    pinned ends ``w = w'' = 0``, clamped ``w = w' = 0``; the 4x4 determinant's
    root by the secant method in mpmath.
    """
    import mpmath as mp
    EI, m, M = _beam(section, fluid)
    with mp.workdps(dps):
        EI, m, M, V, L, Te = map(mp.mpf, (EI, m, M, V, length, tension))

        def det(w):
            lam = _quartic_roots([EI, 0, M * V ** 2 - Te, 2j * w * M * V, -m * w ** 2],
                                  maxsteps=200, extraprec=60)
            e = [mp.exp(x * L) for x in lam]
            k = 2 if ends == "pinned" else 1
            rows = [[x ** 0 for x in lam], [x ** k for x in lam],
                    [ei for ei in e], [x ** k * ei for x, ei in zip(lam, e)]]
            return mp.det(mp.matrix(rows))
        root = mp.findroot(det, (mp.mpc(guess), mp.mpc(guess * (1 + 1e-4))), solver="secant",
                           tol=mp.mpf(10) ** (-2 * dps // 3))
        return complex(root)


def cantilever_model(V: float, section: Section = SECTION, length: float = LENGTH,
                     fluid: Fluid = WATER) -> Model:
    """Clamped at A (the inlet), free at B (the outlet, discharging a free jet)."""
    nodes = [Node("A", (0.0, 0.0, 0.0), fixed=("ux", "uy", "uz", "rx", "ry", "rz"),
                  fluid="closed"),
             Node("B", (0.0, 0.0, length), fluid="open")]
    return Model(fluid, nodes, [Pipe("P", "A", "B", section, mean_velocity=V)],
                 name=f"cantilever, V = {V:g} m/s")


def euler_cantilever_root(V: float, guess: complex, section: Section = SECTION,
                          length: float = LENGTH, fluid: Fluid = WATER, dps: int = 30) -> complex:
    """Exact Euler-Bernoulli eigenvalue [rad/s] of the cantilevered pipe discharging fluid.

    End conditions of Gregory & Païdoussis (1966; Païdoussis 1998, ch. 3):
    ``w = dw/dx = 0`` at the clamped inlet, ``d2w/dx2 = d3w/dx3 = 0`` at the
    free outlet (no moment, no wall shear: the jet takes its momentum away).
    """
    import mpmath as mp
    EI, m, M = _beam(section, fluid)
    with mp.workdps(dps):
        EI, m, M, V, L = map(mp.mpf, (EI, m, M, V, length))

        def det(w):
            lam = _quartic_roots([EI, 0, M * V ** 2, 2j * w * M * V, -m * w ** 2],
                                 maxsteps=200, extraprec=60)
            e = [mp.exp(x * L) for x in lam]
            return mp.det(mp.matrix([[1] * 4, list(lam), [x ** 2 * ei for x, ei in zip(lam, e)],
                                     [x ** 3 * ei for x, ei in zip(lam, e)]]))
        g = mp.mpc(guess)
        return complex(mp.findroot(det, (g, g * (1 + 1e-4)), solver="secant",
                                   tol=mp.mpf(10) ** (-2 * dps // 3)))


def cantilever_flutter_u(mode: int = 2) -> float:
    """``u`` at which mode ``mode`` of the cantilever (Euler-Bernoulli) starts to grow.

    The root is followed from ``u = 0`` (``omega = (beta_n L)^2 sqrt(EI/m)/L^2``)
    in steps of 0.5, then the sign change of ``Im omega`` is bisected to 1e-7
    (20 digits: the roots are simple and well separated).
    """
    EI, m, _ = _beam()
    beta_l = {1: 1.8751040687, 2: 4.6940911330, 3: 7.8547574382}[mode]
    k = 1.0 / u_factor()
    w = complex(beta_l ** 2 / LENGTH ** 2 * math.sqrt(EI / m))
    u = 0.0
    while True:
        u_next = u + 0.5
        w_next = euler_cantilever_root(u_next * k, w, dps=20)
        if w_next.imag < 0:
            break
        u, w = u_next, w_next
        if u > 20:
            raise RuntimeError("no flutter of the cantilever below u = 20")
    lo, hi, wl = u, u_next, w
    while hi - lo > 1e-7:
        mid = 0.5 * (lo + hi)
        wm = euler_cantilever_root(mid * k, wl, dps=20)
        if wm.imag > 0:
            lo, wl = mid, wm
        else:
            hi = mid
    return 0.5 * (lo + hi)


def cantilever_rows():
    """Flutter of the cantilevered pipe: eigenvalues around the critical flow, and the report."""
    from ..analysis import flow_stability, natural_frequencies
    Outcome, Row = _rows_types()
    uc = cantilever_flutter_u(2)
    k = 1.0 / u_factor()
    EI, m, M = _beam()
    w0 = 4.6940911330 ** 2 / LENGTH ** 2 * math.sqrt(EI / m)
    rows = []
    data = {"u_c": uc}   # Euler-Bernoulli critical u of mode 2 (6.0049 for this line)
    tol = 10 * _timoshenko_bound(4.6940911330)
    for x in (0.95, 1.05):
        model = cantilever_model(x * uc * k)
        # mode 1 is strongly damped by the flow (damping ratio > 0.5): the region
        # searched holds mode 2 only
        ds = natural_frequencies(model, 0.4, max_damping_ratio=0.2)
        w = ds.omega.values
        z = ds.damping_ratio.values
        j = int(np.argmin(np.abs(w - w0)))
        ref = euler_cantilever_root(x * uc * k, w[j])
        for part, fn in (("Re", np.real), ("Im", np.imag)):
            rows.append(Row("flow_cantilever", f"{part} omega2 / (rad/s) at u = {x:g} u_c",
                            float(fn(ref)), float(fn(w[j])), tol * abs(ref), tolerance_type="abs",
                            note="exact Euler-Bernoulli cantilever (mpmath); tolerance 10 x the "
                                 "shear and rotary-inertia shift of mode 2, times |omega|"))
        st = flow_stability(model, ds)
        rows.append(Row("flow_cantilever", f"modes that flutter at u = {x:g} u_c",
                        0.0 if x < 1 else 2.0, float(len(st["flutter"])), 0.0, tolerance_type="abs",
                        note="mode 2 (in both lateral planes) grows above u_c"))
        data[x] = (w, z)
    return Outcome(rows, data, {})


def plot_cantilever(ax, out, models):
    """Mode-2 eigenvalues below and above the critical flow."""
    for x, mk in ((0.95, "o"), (1.05, "s")):
        w, _ = out.data[x]
        ax.plot(w.real, w.imag, mk, mfc="none", label=f"u = {x:g} u_c")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("Re omega / (rad/s)")
    ax.set_ylabel("Im omega / (rad/s)  (< 0: flutter)")
    ax.legend(fontsize="small")


def galerkin_pinned_frequencies(u: float, n_modes: int = 60, section: Section = SECTION,
                                length: float = LENGTH, fluid: Fluid = WATER) -> np.ndarray:
    """Natural frequencies [rad/s] of the pinned-pinned Euler-Bernoulli pipe with flow by Galerkin.

    ``phi_n = sqrt(2) sin(n pi x)`` (dimensionless ``x = X/L``); with ``beta = M/m``
    and ``tau = t sqrt(EI/m)/L^2`` the gyroscopic system
    ``q'' + 2 sqrt(beta) u B q' + (Lambda - u^2 C) q = 0``,
    ``Lambda = diag((n pi)^4)``, ``C = diag((n pi)^2)``,
    ``B_ij = int phi_i phi_j' = 4 i j / (j^2 - i^2)`` for ``i + j`` odd
    (Païdoussis 1998, ch. 3), solved as a linear eigenproblem of size
    ``2 n``.  Returns the positive frequencies, ascending.
    """
    EI, m, M = _beam(section, fluid)
    n = np.arange(1, n_modes + 1)
    i, j = np.meshgrid(n, n, indexing="ij")
    with np.errstate(divide="ignore", invalid="ignore"):
        B = np.where((i + j) % 2 == 1, 4.0 * i * j / (j ** 2 - i ** 2), 0.0)
    beta = M / m
    K = np.diag((n * np.pi) ** 4 - u ** 2 * (n * np.pi) ** 2)
    G = 2 * math.sqrt(beta) * u * B
    # q = exp(s tau) x: s^2 x + s G x + K x = 0 -> first-order form
    Z = np.zeros_like(K)
    A = np.block([[Z, np.eye(n_modes)], [-K, -G]])
    s = np.linalg.eigvals(A)
    w = np.sort(s.imag[s.imag > 0])
    return w * math.sqrt(EI / m) / length ** 2


def _rows_types():
    from .cases import Outcome, Row
    return Outcome, Row


def _critical_u(ends: str, lo: float, hi: float, rtol: float = 1e-7) -> float:
    """The ``u`` at which :func:`divergence_count` of the line first becomes positive (bisection)."""
    from ..analysis import divergence_count
    k = 1.0 / u_factor()
    if divergence_count(flow_line_model(lo * k, ends)) != 0 or \
            divergence_count(flow_line_model(hi * k, ends)) == 0:
        raise RuntimeError(f"{ends}: divergence not bracketed in u = [{lo}, {hi}]")
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if divergence_count(flow_line_model(mid * k, ends)) == 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def divergence_rows():
    """Critical flow velocities of the pinned-pinned and clamped-clamped lines."""
    from ..analysis import divergence_count
    Outcome, Row = _rows_types()
    rows = []
    data = {}
    for ends, uc in (("pinned", math.pi), ("clamped", 2 * math.pi)):
        tol = 10 * _timoshenko_bound(uc) + 1e-6
        note = (f"Euler-Bernoulli closed form; the Timoshenko line buckles lower by ~ P/kGA < "
                f"{_timoshenko_bound(uc):.1e} relative (the shear and rotary-inertia bound of the "
                "module docstring, x 10), bisection to 1e-7")
        u = _critical_u(ends, 0.9 * uc, 1.1 * uc)
        rows.append(Row("flow_divergence", f"{ends}-{ends}: critical u / pi", uc / math.pi,
                        u / math.pi, tol, note=note))
        k = 1.0 / u_factor()
        counts = [divergence_count(flow_line_model(x * uc * k, ends)) for x in (0.5, 1.01)]
        grid = np.linspace(0.0, 2.4 * math.pi, 49)
        data[ends] = (u, grid, [divergence_count(flow_line_model(x * k, ends)) for x in grid])
        rows.append(Row("flow_divergence", f"{ends}-{ends}: divergence modes at u = 1.01 u_c",
                        2.0, float(counts[1]), 0.0, tolerance_type="abs",
                        note="one static buckling mode per lateral plane (round pipe)"))
    return Outcome(rows, data, {})


def frequency_rows():
    """The fall of the first frequencies with flow: exact Euler-Bernoulli and Galerkin."""
    from ..analysis import natural_frequencies
    Outcome, Row = _rows_types()
    EI, m, M = _beam()
    k = 1.0 / u_factor()
    rows = []
    data = {"u": [], "pipefsi": [], "euler": []}
    for ends, uc, beta0 in (("pinned", math.pi, math.pi), ("clamped", 2 * math.pi, 4.730040745)):
        w0 = beta0 ** 2 / LENGTH ** 2 * math.sqrt(EI / m)
        for x in (0.3, 0.6, 0.9):
            u = x * uc
            ds = natural_frequencies(flow_line_model(u * k, ends), 1.2 * w0 / (2 * math.pi))
            w = 2 * math.pi * ds.frequency.values
            zr = float(np.max(np.abs(ds.damping_ratio.values)))
            guess = w0 * math.sqrt(max(1 - x ** 2, 0.05))
            ref = euler_flow_frequency(u * k, ends, w[0] if w.size else guess)
            # the Timoshenko shift grows like 1 / (1 - (u/uc)^2) as the frequency falls to 0
            tol = 3 * _timoshenko_bound(beta0) / (1 - x ** 2)
            rows.append(Row("flow_frequencies", f"{ends}: f1 / Hz at u = {x:g} u_c",
                            ref.real / (2 * math.pi), w[0] / (2 * math.pi), tol,
                            note="exact Euler-Bernoulli characteristic equation (mpmath); "
                                 "tolerance 3 x the shear and rotary-inertia shift, amplified "
                                 "by 1/(1 - (u/u_c)^2) as the frequency falls"))
            rows.append(Row("flow_frequencies", f"{ends}: damping ratio at u = {x:g} u_c",
                            0.0, zr, 1e-9, tolerance_type="abs",
                            note="undamped line with flow: gyroscopic, conservative; rounding"))
            data["u"].append((ends, x))
            data["pipefsi"].append(w[0] / w0)
            data["euler"].append(ref.real / w0)
    # Galerkin: first two pinned-pinned frequencies at u = pi/2 (both lateral planes equal)
    u = 0.5 * math.pi
    wg = galerkin_pinned_frequencies(u, 60)
    wg2 = galerkin_pinned_frequencies(u, 120)
    conv = float(np.max(np.abs(wg2[:2] - wg[:2]) / wg2[:2]))
    w0 = math.pi ** 2 / LENGTH ** 2 * math.sqrt(EI / m)
    ds = natural_frequencies(flow_line_model(u * k, "pinned"), 4.5 * w0 / (2 * math.pi))
    f = ds.frequency.values[::2]     # one of each pair of lateral planes
    for n in (0, 1):
        tol = 3 * _timoshenko_bound((n + 1) * math.pi) / (1 - (u / ((n + 1) * math.pi)) ** 2) \
            + 10 * conv
        rows.append(Row("flow_frequencies", f"pinned: f{n + 1} / Hz at u = pi/2, Galerkin",
                        wg2[n] / (2 * math.pi), f[n], tol,
                        note=f"120-mode Galerkin (change from 60 modes {conv:.1e}); tolerance 3 x "
                             "the shear and rotary-inertia shift plus 10 x that change"))
    return Outcome(rows, data, {})


def convection_rows():
    """Acoustic modes of a closed-closed liquid column with mean flow: ``n c (1 - M^2) / (2 L)``."""
    from ..analysis import natural_frequencies
    from ..elements.straight import line_properties
    Outcome, Row = _rows_types()
    # a thick, stiff wall without Poisson coupling: the liquid column alone
    rigid = Material(density=7800.0, youngs_modulus=2.0e15, poisson_ratio=0.0, name="rigid")
    sec = Section(inner_diameter=0.05, wall_thickness=0.01, material=rigid, name="rigid")
    L, V = 10.0, 30.0
    p = line_properties(sec, WATER)
    c = 1.0 / math.sqrt(WATER.density * p.inv_Ke.real)
    Mach = V / c
    nodes = [Node("A", (0.0, 0.0, 0.0), fixed=("ux", "uy", "uz", "rx", "ry", "rz"), fluid="closed"),
             Node("B", (0.0, 0.0, L), fixed=("ux", "uy", "uz", "rx", "ry", "rz"), fluid="closed")]
    model = Model(WATER, nodes, [Pipe("P", "A", "B", sec, mean_velocity=V)], name="column with flow")
    f_ref = np.array([n * c * (1 - Mach ** 2) / (2 * L) for n in (1, 2, 3)])
    ds = natural_frequencies(model, 3.5 * c / (2 * L))
    kinds = list(ds["kind"].values)
    f = ds.frequency.values[[i for i, kd in enumerate(kinds) if "liquid" in str(kd)]]
    rows = [Row("flow_convection", f"f{n} / Hz (M = {Mach:.3f})", float(f_ref[n - 1]),
                float(f[n - 1]) if f.size >= n else float("nan"), 1e-8,
                note="closed form of the same model (rigid wall): RTOL_EXACT")
            for n in (1, 2, 3)]
    return Outcome(rows, {"f": f, "f_ref": f_ref}, {})


def plot_divergence(ax, out, models):
    """Divergence count against u, with the critical values pi and 2 pi."""
    for ends, mk in (("pinned", "o"), ("clamped", "s")):
        _, grid, counts = out.data[ends]
        ax.step(grid / math.pi, counts, where="post", label=f"{ends}-{ends} (pipefsi)")
    for x in (1, 2):
        ax.axvline(x, color="k", lw=0.6, ls=":")
    ax.set_xlabel("u / pi")
    ax.set_ylabel("modes passed through 0 Hz")
    ax.legend(fontsize="small")


def plot_frequencies(ax, out, models):
    """f1 / f1(u = 0) against u / u_c: pipefsi and the Euler-Bernoulli root."""
    d = out.data
    for ends, mk in (("pinned", "o"), ("clamped", "s")):
        sel = [i for i, (e, _) in enumerate(d["u"]) if e == ends]
        x = [d["u"][i][1] for i in sel]
        ax.plot(x, [d["pipefsi"][i] for i in sel], mk, mfc="none", label=f"{ends} (pipefsi)")
        ax.plot(x, [d["euler"][i] for i in sel], "k+", ms=9)
    xx = np.linspace(0, 1, 50)
    ax.plot(xx, np.sqrt(1 - xx ** 2), "k:", lw=0.8, label="sqrt(1 - (u/u_c)^2), no Coriolis")
    ax.set_xlabel("u / u_c")
    ax.set_ylabel("f1 / f1(u = 0)")
    ax.legend(fontsize="small", title="+ exact Euler-Bernoulli")


def plot_convection(ax, out, models):
    """Convected acoustic modes of the column."""
    n = np.arange(1, out.data["f_ref"].size + 1)
    ax.plot(n, out.data["f"][:n.size], "o", mfc="none", label="pipefsi")
    ax.plot(n, out.data["f_ref"], "k+", ms=10, label="n c (1 - M^2) / (2 L)")
    ax.set_xlabel("mode n")
    ax.set_ylabel("frequency / Hz")
    ax.legend(fontsize="small")


# ------------------------------------------------------------ pressurisation and tension

#: static loads of the pressurisation rows: (mean pressure [Pa], mean tension [N], axial_restraint)
PRESSURE_LOADS = ((1.0e5, 0.0, "restrained"), (1.0e5, 0.0, "sliding"),
                  (-5.0e4, 0.0, "restrained"), (1.0e5, 50.0, "sliding"))


def _dimensionless_loads(p: float, T: float, restraint: str) -> tuple[float, float, float]:
    """``Pi = p Af L^2/EI``, ``Gamma = T L^2/EI`` and ``delta`` from the inputs (Païdoussis 1998,
    ch. 3), independent of pipefsi's :func:`pipefsi.elements.flow.effective_tension`."""
    EI, _, _ = _beam()
    Af = math.pi * (0.5 * SECTION.inner_diameter) ** 2
    return p * Af * LENGTH ** 2 / EI, T * LENGTH ** 2 / EI, 1.0 if restraint == "restrained" else 0.0


def pressurised_critical_u(p: float, T: float, restraint: str) -> float:
    """Pinned-pinned divergence ``u_c = sqrt(pi^2 - Pi (1 - 2 nu delta) + Gamma)`` (Euler-Bernoulli)."""
    Pi, Gamma, delta = _dimensionless_loads(p, T, restraint)
    nu = SECTION.material.poisson_ratio
    return math.sqrt(math.pi ** 2 - Pi * (1.0 - 2.0 * nu * delta) + Gamma)


def tensioned_beam_frequency(n: int, T: float) -> float:
    """``omega_n = (n pi/L)^2 sqrt(EI/m) sqrt(1 + T L^2/(n^2 pi^2 EI))`` [rad/s] of the
    pinned-pinned Euler-Bernoulli beam under the axial tension ``T`` [N] (negative: compression)."""
    EI, m, _ = _beam()
    k = n * math.pi / LENGTH
    return k ** 2 * math.sqrt(EI / m) * math.sqrt(1.0 + T / (EI * k ** 2))


def _shear_ratio(T: float) -> float:
    """``|T| / (kappa G A)``: the relative difference between Timoshenko beams whose axial load
    follows the axis (Engesser, pipefsi) or the section normal (Haringx)."""
    mat = SECTION.material
    return abs(T) / (SECTION.kappa * mat.shear * SECTION.wall_area)


def pressurisation_rows():
    """Divergence with pressure and tension; the tensioned beam; flow with pressure."""
    from ..analysis import divergence_count, natural_frequencies
    Outcome, Row = _rows_types()
    k = 1.0 / u_factor()
    EI, m, M = _beam()
    rows, data = [], {"divergence": [], "beam": []}
    # 1. pinned-pinned divergence velocity under pressure and tension
    for p, T, hold in PRESSURE_LOADS:
        uc = pressurised_critical_u(p, T, hold)

        def count(u, p=p, T=T, hold=hold):
            return divergence_count(flow_line_model(u * k, mean_pressure=p, mean_tension=T,
                                                    axial_restraint=hold))
        lo, hi = 0.9 * uc, 1.1 * uc
        if count(lo) != 0 or count(hi) == 0:
            raise RuntimeError(f"divergence not bracketed for p = {p:g} Pa, T = {T:g} N")
        while hi - lo > 1e-7 * hi:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if count(mid) == 0 else (lo, mid)
        u = 0.5 * (lo + hi)
        # the Timoshenko line buckles lower by ~ P/kGA relative (P = its buckling load
        # pi^2 EI/L^2 in u^2 terms); times the ratio of the bending part to u_c^2
        tol = 10 * _timoshenko_bound(math.pi) * math.pi ** 2 / uc ** 2 + 1e-6
        rows.append(Row("flow_pressurisation",
                        f"pinned: critical u at p = {p / 1e3:g} kPa, T = {T:g} N, {hold}", uc, u,
                        tol, note="u_c^2 = pi^2 - Pi (1 - 2 nu delta) + Gamma (Païdoussis "
                                  "eqs. 3.37-3.38, Euler-Bernoulli); tolerance 10 x the "
                                  "shear and rotary-inertia shift, bisection to 1e-7"))
        data["divergence"].append((p, T, hold, uc, u))
    # 2. the pinned-pinned beam under axial tension and compression, at rest
    Te_buckle = -math.pi ** 2 * EI / LENGTH ** 2
    for T in (60.0, -6.0):      # Gamma = T L^2/EI = 4.8 and -0.48
        ds = natural_frequencies(flow_line_model(0.0, mean_tension=T),
                                 1.1 * tensioned_beam_frequency(3, T) / (2 * math.pi))
        f = ds.frequency.values[::2]            # one of each pair of lateral planes
        for n in (1, 2, 3):
            ref = tensioned_beam_frequency(n, T) / (2 * math.pi)
            # shear and rotary inertia act on the bending part of omega^2 (amplified where
            # a compression lowers omega^2), plus Engesser's O(T/kGA)
            bend = 1.0 / abs(1.0 + T * LENGTH ** 2 / (n ** 2 * math.pi ** 2 * EI))
            tol = 3 * _timoshenko_bound(n * math.pi) * bend + 3 * _shear_ratio(T)
            rows.append(Row("flow_pressurisation", f"tension {T:g} N: f{n} / Hz", ref,
                            float(f[n - 1]), tol,
                            note="(n pi/L)^2 sqrt(EI/m) sqrt(1 + T L^2/(n^2 pi^2 EI)) / 2 pi "
                                 "(Euler-Bernoulli); tolerance 3 x the shear and rotary-inertia "
                                 "shift of the bending part plus 3 T/kGA"))
            data["beam"].append((T, n, ref, float(f[n - 1])))
    # 3. Euler buckling of the compressed beam (no flow): 2 modes (both planes) past 0 Hz
    for x, expect in ((0.99, 0.0), (1.01, 2.0)):
        n_div = divergence_count(flow_line_model(0.0, mean_tension=x * Te_buckle))
        rows.append(Row("flow_pressurisation", f"compression {x:g} x pi^2 EI/L^2: modes past 0 Hz",
                        expect, float(n_div), 0.0, tolerance_type="abs",
                        note="Euler buckling load pi^2 EI/L^2 (Timoshenko: lower by ~1e-5)"))
    # 4. flow and pressure together: the exact Euler-Bernoulli equation with M V^2 - T_e
    p, T, hold = 1.0e5, 0.0, "restrained"
    Pi, Gamma, delta = _dimensionless_loads(p, T, hold)
    Te = (Gamma - Pi * (1.0 - 2.0 * SECTION.material.poisson_ratio * delta)) * EI / LENGTH ** 2
    uc = pressurised_critical_u(p, T, hold)
    w_rest = tensioned_beam_frequency(1, Te)
    for x in (0.3, 0.6):
        u = x * uc
        model = flow_line_model(u * k, mean_pressure=p, mean_tension=T, axial_restraint=hold)
        ds = natural_frequencies(model, 1.2 * w_rest / (2 * math.pi))
        w1 = 2 * math.pi * float(ds.frequency.values[0])
        ref = euler_flow_frequency(u * k, "pinned", w1, tension=Te)
        tol = 3 * _timoshenko_bound(math.pi) * math.pi ** 2 / uc ** 2 / (1 - x ** 2)
        rows.append(Row("flow_pressurisation", f"pinned, p = {p / 1e3:g} kPa {hold}: f1 / Hz at "
                        f"u = {x:g} u_c", ref.real / (2 * math.pi), w1 / (2 * math.pi), tol,
                        note="exact Euler-Bernoulli characteristic equation with M V^2 - T_e "
                             "(mpmath); tolerance 3 x the shear and rotary-inertia shift of "
                             "the bending part, amplified as the frequency falls"))
    return Outcome(rows, data, {})


def plot_pressurisation(ax, out, models):
    """Critical u against the closed form, for each static load."""
    d = out.data["divergence"]
    x = np.arange(len(d))
    ax.plot(x, [r[3] for r in d], "k+", ms=12, label="sqrt(pi^2 - Pi (1 - 2 nu delta) + Gamma)")
    ax.plot(x, [r[4] for r in d], "o", mfc="none", label="pipefsi (bisection on the count)")
    ax.set_xticks(x, [f"{r[0] / 1e3:g} kPa\n{r[1]:g} N\n{r[2]}" for r in d], fontsize="small")
    ax.axhline(math.pi, color="k", lw=0.6, ls=":")
    ax.set_ylabel("pinned-pinned critical u")
    ax.legend(fontsize="small")


# ------------------------------------------------------------ bends with flow

#: radius [m] and mean velocity [m/s] of the quarter bend of :func:`bend_polygon_rows`
BEND_RADIUS = 2.0
BEND_VELOCITY = 20.0
#: radius [m] of the clamped semicircle of :func:`semicircle_rows` (its flows up to
#: u = 3 pi stay below 40 m/s)
SEMICIRCLE_RADIUS = 6.0
#: frequencies [Hz] of its forced responses (below, between and above its first modes)
BEND_FREQUENCIES = (0.7, 1.9, 3.3, 7.7, 13.1)
#: pieces of the polygons whose Richardson extrapolation is the reference
POLYGON_PIECES = (32, 64, 128)
#: restraints of a clamped node
CLAMPED = ("ux", "uy", "uz", "rx", "ry", "rz")


def poisson_free_section(section: Section = SECTION) -> Section:
    """``section`` with a wall of Poisson ratio 0 (no Poisson coupling of wall and liquid)."""
    mat = dataclasses.replace(section.material, poisson_ratio=0.0, name="steel, nu = 0")
    return dataclasses.replace(section, material=mat)


def arc_flow_model(V: float, angle: float = 0.5 * math.pi, radius: float = BEND_RADIUS,
                   section: Section = SECTION, fluid: Fluid = WATER) -> Model:
    """An arc about the origin in the x-y plane: two equal bends A-C-B, clamped and
    closed at A and B.

    Parameters
    ----------
    V : float
        Mean velocity [m/s] in both bends (from A to B).
    angle : float
        Arc angle [rad] (below 2 pi; each bend takes half).
    radius : float
        [m].
    section, fluid : Section, Fluid
    """
    pos = [(radius * math.cos(a), radius * math.sin(a), 0.0) for a in (0.0, angle / 2, angle)]
    nodes = [Node("A", pos[0], fixed=CLAMPED, fluid="closed"), Node("C", pos[1]),
             Node("B", pos[2], fixed=CLAMPED, fluid="closed")]
    els = [Bend("B1", "A", "C", section, center=(0.0, 0.0, 0.0), mean_velocity=V),
           Bend("B2", "C", "B", section, center=(0.0, 0.0, 0.0), mean_velocity=V)]
    return Model(fluid, nodes, els, name=f"arc of {math.degrees(angle):.0f} deg, V = {V:g} m/s")


def polygon_flow_model(V: float, n: int, angle: float = 0.5 * math.pi,
                       radius: float = BEND_RADIUS, section: Section = SECTION,
                       fluid: Fluid = WATER) -> Model:
    """The arc of :func:`arc_flow_model` as ``n`` straight pipes, each with the
    effective tension ``rho_f Af V^2``: the membrane steady state of the bend,
    in which no corner needs a support.

    Parameters
    ----------
    V : float
        Mean velocity [m/s].
    n : int
        Pipes (even: the middle node is ``C``).
    angle, radius, section, fluid
        As :func:`arc_flow_model`.
    """
    a = np.linspace(0.0, angle, n + 1)
    names = [f"N{i}" for i in range(n + 1)]
    names[n // 2] = "C"
    names[0], names[n] = "A", "B"
    nodes = [Node(nm, (radius * math.cos(t), radius * math.sin(t), 0.0),
                  fixed=CLAMPED if i in (0, n) else (),
                  fluid="closed" if i in (0, n) else None) for i, (nm, t) in enumerate(zip(names, a))]
    gamma = fluid.density * section.fluid_area * V ** 2
    els = [Pipe(f"P{i}", names[i], names[i + 1], section, mean_velocity=V, mean_tension=gamma)
           for i in range(n)]
    return Model(fluid, nodes, els, name=f"polygon of {n}, V = {V:g} m/s")


#: the responses of :func:`arc_responses`
ARC_RESPONSES = ("C:ux", "C:uy", "C:rz", "C:p")


def arc_responses(model: Model) -> np.ndarray:
    """In-plane responses at C to a force ``fx`` at C, ``(4, n_freq)`` complex."""
    from ..analysis import frequency_response
    ds = frequency_response(model, np.array(BEND_FREQUENCIES), excite="C:fx",
                            respond=list(ARC_RESPONSES))
    return np.array([np.asarray(ds[k].values) for k in ARC_RESPONSES])


def polygon_limit(V: float, section: Section = SECTION) -> np.ndarray:
    """Richardson extrapolation of the polygons' responses (error ``O(n^-2)``, :data:`POLYGON_PIECES`),
    ``(2, 4, n_freq)``: from the first two and from the last two polygons."""
    H = [arc_responses(polygon_flow_model(V, n, section=section)) for n in POLYGON_PIECES]
    return np.array([(4 * H[1] - H[0]) / 3, (4 * H[2] - H[1]) / 3])


def bend_polygon_rows():
    """The quarter bend with flow against the limit of polygons of straight pipes with flow."""
    _, Row = _rows_types()
    rows = []
    data = {}
    for label, sec in (("nu = 0", poisson_free_section()), ("nu = 0.3", SECTION)):
        Hb = arc_responses(arc_flow_model(BEND_VELOCITY, section=sec))
        H0 = arc_responses(arc_flow_model(0.0, section=sec))
        lim = polygon_limit(BEND_VELOCITY, sec)
        data[label] = (Hb, H0, lim)
        for i, q in enumerate(ARC_RESPONSES):
            err = float(np.max(np.abs(Hb[i] / lim[1, i] - 1.0)))
            effect = float(np.max(np.abs(Hb[i] / H0[i] - 1.0)))
            if q == "C:p" and label == "nu = 0.3":
                tol, note = 1e-4, (
                    "the polygon's corner nodes keep one pressure (the Bernoulli change of a "
                    "corner neglected, docs/flow.md): in the limit they leave out the bend's "
                    "Poisson-Bernoulli term rho_f V^2 (alpha/Af) kappa Qx, which vanishes with "
                    "nu = 0 (row above); measured 2.1e-5")
            else:
                tol, note = 2e-6, (
                    "Richardson limit of 64 and 128 straight pipes, its own error ~3e-7 (the "
                    "change from the limit of 32 and 64); the tolerance is below 1 % of the "
                    "flow's effect")
            rows.append(Row("flow_bend", f"quarter bend, {label}: max |H / H_polygon - 1| of "
                            f"{q} (flow changes it by {effect:.1e})", 0.0, err, tol,
                            tolerance_type="abs", note=note))
    return rows, data


def semicircle_rows():
    """The clamped-clamped semicircle does not diverge (Païdoussis 1998, sec. 6.4)."""
    from ..analysis import divergence_count, natural_frequencies
    _, Row = _rows_types()
    angle, R = math.pi, SEMICIRCLE_RADIUS
    L = R * angle
    k = 1.0 / u_factor(length=L)
    rows = []
    us = np.array([0.0, 1.0, 2.0, 2.5, 3.0]) * math.pi
    u_line = np.array([0.0, 0.5, 1.0, 1.5, 1.8, 1.95]) * math.pi   # below its divergence
    fmax = 1.5 * float(natural_frequencies(arc_flow_model(0.0, angle, R), 1.0).frequency.values[0])
    f_arc = [float(natural_frequencies(arc_flow_model(u * k, angle, R), fmax).frequency.values[0])
             for u in us]
    f_line = [float(natural_frequencies(flow_line_model(u * k, "clamped", length=L),
                                        fmax).frequency.values[0]) for u in u_line]
    for x in (1.0, 2.5, 3.0):
        rows.append(Row("flow_bend", f"clamped semicircle: divergence modes at u = {x:g} pi",
                        0.0, float(divergence_count(arc_flow_model(x * math.pi * k, angle, R))), 0.0,
                        tolerance_type="abs",
                        note="Païdoussis 1998, sec. 6.4 (Misra, Païdoussis & Van 1988): with the "
                             "steady combined force of the turning flow, a clamped-clamped "
                             "curved pipe does not lose stability"))
    rows.append(Row("flow_bend", "straight clamped line of the same length: divergence modes at "
                    "u = 2.5 pi", 2.0,
                    float(divergence_count(flow_line_model(2.5 * math.pi * k, "clamped", length=L))),
                    0.0, tolerance_type="abs",
                    note="the contrast: a straight clamped-clamped pipe diverges at u = 2 pi, "
                         "in both planes"))
    return rows, {"u": us, "f_arc": np.array(f_arc), "u_line": u_line, "f_line": np.array(f_line)}


def bend_rows():
    """Rows of the ``flow_bend`` case: :func:`bend_polygon_rows` and :func:`semicircle_rows`."""
    Outcome, _ = _rows_types()
    r1, d1 = bend_polygon_rows()
    r2, d2 = semicircle_rows()
    return Outcome(r1 + r2, {"polygon": d1, "semicircle": d2}, {})


def plot_bend(ax, out, models):
    """f1 / f1(u = 0) of the clamped semicircle and of the straight clamped line against u."""
    d = out.data["semicircle"]
    ax.plot(d["u"] / math.pi, d["f_arc"] / d["f_arc"][0], "o-", mfc="none",
            label="clamped semicircle, bend with flow")
    ax.plot(d["u_line"] / math.pi, d["f_line"] / d["f_line"][0], "s--", mfc="none",
            label="straight clamped line of the same length")
    ax.axvline(2.0, color="k", lw=0.6, ls=":", label="its divergence, u = 2 pi")
    ax.set_xlabel("u / pi")
    ax.set_ylabel("f1 / f1(u = 0)")
    ax.set_ylim(bottom=0.0)
    ax.legend(fontsize="small")
