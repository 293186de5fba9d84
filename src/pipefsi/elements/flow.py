"""Pipe, hose or bend with a mean flow: field equations and end stiffness.

A separate kernel path, used only for line elements whose ``mean_velocity``
``V`` is not zero (:func:`pipefsi.elements.line.line_kernel`); ``V = 0`` goes
through the closed forms of :mod:`pipefsi.elements.straight` unchanged.

Field equations (docs/flow.md, after Païdoussis, *Fluid-Structure
Interactions: Slender Structures and Axial Flow*, vol. 1, 1998, ch. 3,
eq. (3.38); the liquid as a plug flow that follows the pipe axis), with
``beta = rho_f Af V``, ``gamma = rho_f Af V^2`` and ``xi = uz + zeta/Af``
the axial displacement of the liquid particles (Lagrangian, so that the
liquid velocity is ``(j omega + V d/dz) xi``):

* lateral x-z plane, state ``(ux, ry, Fx, My)``::

      Q   = Fx + j omega beta ux + (gamma - T_e) ux'     (wall shear force)
      ux' = ry + Q / kGA
      ry' = My / EI
      Fx' = -omega^2 m ux + j omega beta ux'
      My' = -Q - omega^2 r ry

  and the y-z plane alike with ``ry -> -rx``, ``My' = -Q -> Mx' = +Q``;
  ``T_e`` the static effective tension (:func:`effective_tension`: the
  wall's mean tension less the mean pressure's force ``p Af``);
  eliminating ``Q`` and ``Fx`` in the Euler-Bernoulli limit gives
  Païdoussis's eq. (3.38) without gravity,
  ``EI w'''' + (rho_f Af V^2 - T_e) w'' + 2 rho_f Af V w_dot' + m w_ddot = 0``;
* axial, state ``(uz, zeta, Fz, P)``, ``N = Fz + J + Af P`` the wall's axial
  force (``J`` below)::

      xi'  = (alpha/Af) N - P/Ke                          (continuity, as at rest)
      uz'  = N/EA - alpha P                               (wall)
      Fz'  = -omega^2 (rho_t At uz + rho_f Af xi) + j omega beta uz'
      P'   = -rho_f D^2 xi + f,   D = j omega + V d/dz    (liquid momentum)

  ``f = omega^2 (rho_v - rho_f) zeta / Af`` the laminar wall friction of
  :func:`pipefsi.elements.straight.womersley_density` (on the relative motion,
  as at rest); ``xi''`` comes from differentiating the continuity equation
  with ``N' = -omega^2 rho_t At uz + Af f`` (the wall's own balance);
* torsion: unchanged.

A bend (``curvature`` ``kappa``, in its turning frame) is taken about its
membrane steady state, whose wall carries the turning flow's thrust
(``T_wall = p Af + gamma``, so ``gamma - T_e = 0``): the relations above
hold for the global derivatives of the vectors, with one more term, the
Poisson-Bernoulli coupling of the wall's shear into the liquid's momentum
(:func:`_bend_flow_terms`, docs/flow.md#bends).

With flow the force states are **the total force minus the momentum flux**
through the section (relative to the wall): ``F = F_wall - P Af e - J`` with
``J = beta (j omega u_lateral + V u_lateral')`` laterally and ``J = rho_f Af
(V^2 xi' + j omega V (2 xi - uz))`` axially.  With that meaning the node rules of
:mod:`pipefsi.state` are the momentum balance of a massless node: they hold
unchanged where lines with and without flow meet; at an outlet, where a free
jet takes the flux away, the node balance is on ``F + J``
(:func:`outlet_stiffness`).  ``zeta`` stays the liquid
volume displaced through the (moving) section, so the volume balance is
unchanged too.

Without the Hamiltonian structure of the line at rest the end stiffness is
not symmetric (the gyroscopic terms are odd in ``V``): it is computed from
field matrices of short pieces (``expm`` of each block, :func:`expm_batch`)
joined by halving (:func:`flow_stiffness`), with the general, non-symmetric
forms of the condensation.  At ``omega = 0`` the gyroscopic terms vanish and
the static stiffness is symmetric again (a beam under the compressive load
``rho_f Af V^2``): there the clamped-end counts of the joins are meaningful
(:func:`pipefsi.analysis.divergence_count`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..state import N_STATE
from .bend import IN_PLANE, OUT_OF_PLANE, add_curvature, expm_batch, state_scales
from .stiffness import END_ORDER, END_SIGN, doublings, negative_count
from .straight import BLOCKS, LineProperties, bound_frequencies, womersley_density

__all__ = ["effective_tension", "flow_system_matrix", "flow_field_matrices", "flow_max_wavenumber",
           "flow_stiffness", "general_stiffness_from_transfer", "general_join",
           "wall_axial_force", "momentum_flux_rows", "outlet_stiffness"]


def effective_tension(section, mean_pressure: float, mean_tension: float,
                      restrained: bool) -> float:
    """Static effective tension ``T_e = T_wall - p Af`` [N] of a straight line.

    Païdoussis (1998), vol. 1, eqs. (3.36)-(3.38): the lateral equation of a
    pipe holds ``(M U^2 - T + p A (1 - 2 nu delta)) w''``, i.e. ``M U^2 - T_e``
    with ``T_e = T + 2 nu delta p Af - p Af``.  ``T`` is the wall's mean
    axial tension apart from the pressure's Poisson part; an axially
    restrained line (``delta = 1``), whose wall would shorten under pressure
    (its hoop expansion), gains the tension ``2 nu p Af``; a line free to
    slide (``delta = 0``) does not.  ``2 nu p Af`` holds for thick walls
    too (Lamé: ``sigma_r + sigma_theta = 2 p Ri^2 / (Ro^2 - Ri^2)``, so the
    restrained ``sigma_z At = nu (sigma_r + sigma_theta) At = 2 nu p Af``) and
    equals ``EA alpha p`` of the axial block (docs/theory.md) for both wall
    models; for an orthotropic wall ``nu`` is ``nu_z_theta``.

    Parameters
    ----------
    section : pipefsi.materials.Section
    mean_pressure : float
        Mean gauge pressure ``p`` [Pa] of the liquid (inside above outside).
    mean_tension : float
        Mean axial wall tension ``T`` [N] apart from the Poisson part
        (negative: compression).
    restrained : bool
        Whether the line is held axially (``delta = 1``) or free to slide (0).

    Returns
    -------
    float
    """
    Af = section.fluid_area
    nu = section.material.poisson_ratio
    delta = 1.0 if restrained else 0.0
    return float(mean_tension - mean_pressure * Af * (1.0 - 2.0 * nu * delta))


def flow_system_matrix(p: LineProperties, V: float, omega: np.ndarray, *,
                       tension: float = 0.0, curvature: float = 0.0) -> np.ndarray:
    """The local ``A(omega)`` of ``dS/ds = A S`` with mean velocity ``V`` [m/s], ``(n, 14, 14)``.

    Parameters
    ----------
    p : LineProperties
    V : float
        Mean velocity of the liquid along the local ``ez`` [m/s].
    omega : (n,) array
        Angular frequencies [rad/s], complex allowed.
    tension : float, optional
        Static effective tension ``T_e = T_wall - p Af`` [N] (:func:`effective_tension`;
        negative: compression); it enters the lateral blocks beside ``gamma``.
        Must be 0 in a bend.
    curvature : float, optional
        ``1/R`` [1/m] of a bend (0: straight), in the bend's turning frame
        (:mod:`pipefsi.elements.bend`).  The bend is linearised about its
        membrane steady state, whose wall carries ``T_wall = p Af + gamma``
        (the steady combined force ``T_e - gamma`` vanishes, as it must on
        a curved axis without steady bending): so ``gamma - T_e = 0``
        here, and the flow adds, besides the straight line's terms written
        for global derivatives, the terms of :func:`_bend_flow_terms`.
    """
    if curvature != 0.0 and tension != 0.0:
        raise ValueError("flow_system_matrix: a bend carries no given static tension "
                         "(its steady wall force is p Af + rho_f Af V^2)")
    omega = np.atleast_1d(np.asarray(omega, dtype=complex))
    n = omega.shape[0]
    jw = 1j * omega
    w2 = omega ** 2
    beta = p.rho_f * p.Af * V
    gamma = beta * V
    p = _at(p, omega)      # the wall moduli at each frequency (viscoelastic walls), (n,)
    A = np.zeros((n, N_STATE, N_STATE), dtype=complex)
    # ---- lateral blocks, order (u, theta, F, M); sgn = +1 (x-z) / -1 (y-z);
    # g = gamma - T_e: the centrifugal load less the static effective tension
    # (0 in a bend, whose steady wall tension is p Af + gamma)
    g = 0.0 if curvature != 0.0 else gamma - tension
    d = 1.0 - g / p.kGA
    for name, sgn in (("lateral_x", 1.0), ("lateral_y", -1.0)):
        iu, it, iF, iM = BLOCKS[name]
        # u' = [sgn theta + (F + j w beta u) / kGA] / d
        du = np.zeros((n, N_STATE), dtype=complex)
        du[:, it] = sgn / d
        du[:, iF] = 1.0 / (p.kGA * d)
        du[:, iu] = jw * beta / (p.kGA * d)
        A[:, iu] = du
        A[:, it, iM] = 1.0 / p.EI
        # F' = -w^2 m u + j w beta u'
        A[:, iF] = jw[:, None] * beta * du
        A[:, iF, iu] += -w2 * p.m
        # M' = -sgn Q - w^2 r theta,  Q = F + j w beta u + (gamma - T_e) u'
        Q = g * du
        Q[:, iF] += 1.0
        Q[:, iu] += jw * beta
        A[:, iM] = -sgn * Q
        A[:, iM, it] += -w2 * p.r
    # ---- axial block, order (uz, zeta, Fz, P)
    iu, iz, iF, iP = BLOCKS["axial"]
    Af, rf = p.Af, p.rho_f
    EA, al, iK = p.EA[:, None], p.alpha[:, None], p.inv_Ke[:, None]      # (n, 1)
    a = al / Af
    rho_v = womersley_density(p, omega)
    xi, dxi, N = _axial_rows(p, V, omega)
    fr = np.zeros((n, N_STATE), dtype=complex)
    fr[:, iz] = w2 * (rho_v - rf) / Af
    duz = N / EA
    duz[:, iP] -= al[:, 0]
    A[:, iu] = duz
    A[:, iz] = Af * (dxi - duz)
    # Fz' = -w^2 (rho_t At uz + rf Af xi) + j w beta uz'
    A[:, iF] = jw[:, None] * beta * duz - w2[:, None] * rf * Af * xi
    A[:, iF, iu] += -w2 * p.rho_t_At
    # N' = -w^2 rho_t At uz + Af f;  xi'' = a N' - iK P'
    dN = Af * fr
    dN[:, iu] += -w2 * p.rho_t_At
    # P' = -rf (-w^2 xi + 2 j w V xi' + V^2 xi'') + f
    #    = w^2 rf xi - 2 j w V rf xi' - rf V^2 (a N' - iK P') + f
    rhs = w2[:, None] * rf * xi - 2.0 * jw[:, None] * V * rf * dxi - rf * V ** 2 * a * dN + fr
    A[:, iP] = rhs / (1.0 - rf * V ** 2 * iK)
    # ---- torsion, order (rz, Mz): unchanged
    ir, iM = BLOCKS["torsion"]
    A[:, ir, iM] = 1.0 / p.GJ
    A[:, iM, ir] = -w2 * p.rhoJ
    if curvature != 0.0:
        _bend_flow_terms(A, p, V, omega, curvature)
    return A


def _bend_flow_terms(A: np.ndarray, p: LineProperties, V: float, omega: np.ndarray,
                     kappa: float) -> None:
    """The terms of a bend with flow beyond the straight line's, added to ``A`` in place.

    ``p`` at the frequencies (:func:`_at`).  About the bend's membrane
    steady state (``gamma - T_e = 0``) the straight line's relations hold
    for the global derivatives of the vectors (docs/flow.md#bends): the
    momentum flux through a section follows the deformed tangent there,
    ``J_lateral = beta (j omega u + V u')``, and the liquid's axial balance
    keeps its form with the liquid's axial strain ``xi' - kappa ux``.  Two
    kinds of terms remain:

    * the wall's axial balance ``N' = -omega^2 rho_t At uz + Af f + kappa Qx``
      (the wall shear ``Qx = Fx + j omega beta ux`` turning with the arc),
      which enters the liquid's momentum through ``xi'' = (alpha/Af) N' - P'/Ke``;
    * the rotating frame's ``-Omega x v`` of ``u, theta, F, M``
      (:func:`pipefsi.elements.bend.add_curvature`).
    """
    Af, rf = p.Af, p.rho_f
    beta = rf * Af * V
    iu, _, iF, _ = BLOCKS["lateral_x"]
    iP = BLOCKS["axial"][3]
    # P' (1 - rf V^2 / Ke) = ... - rf V^2 (alpha/Af) N',  N' += kappa (Fx + j w beta ux)
    g = -rf * V ** 2 * kappa * (p.alpha / Af) / (1.0 - rf * V ** 2 * p.inv_Ke)
    A[:, iP, iF] += g
    A[:, iP, iu] += g * 1j * omega * beta
    add_curvature(A, kappa)


def _at(p: LineProperties, omega: np.ndarray) -> LineProperties:
    """``p`` at the frequencies ``omega`` (:meth:`LineProperties.at`), its wall moduli
    ``EI, kGA, GJ, EA, alpha, inv_Ke`` as ``(n,)`` complex arrays (also when constant)."""
    n = omega.shape[0]
    q = p.at(omega)
    return dataclasses.replace(q, **{k: np.broadcast_to(np.asarray(getattr(q, k), complex), (n,))
                                     for k in ("EI", "kGA", "GJ", "EA", "alpha", "inv_Ke")})


def _axial_rows(p: LineProperties, V: float, omega: np.ndarray):
    """Rows over the 14-state of ``xi``, ``xi'`` and the wall's axial force ``N``, ``(n, 14)`` each."""
    omega = np.atleast_1d(np.asarray(omega, dtype=complex))
    n = omega.shape[0]
    jw = 1j * omega
    p = _at(p, omega)
    iu, iz, iF, iP = BLOCKS["axial"]
    Af, rf = p.Af, p.rho_f
    al, iK = p.alpha[:, None], p.inv_Ke[:, None]     # (n, 1)
    a = al / Af
    xi = np.zeros((n, N_STATE), dtype=complex)
    xi[:, iu] = 1.0
    xi[:, iz] = 1.0 / Af
    # xi' (1 - a rf Af V^2) = a (Fz + Af P + rf Af j w V (2 xi - uz)) - iK P
    jvec = rf * Af * jw[:, None] * V * (2.0 * xi)
    jvec[:, iu] -= rf * Af * jw * V
    num = a * jvec
    num[:, iF] += a[:, 0]
    num[:, iP] += (a * Af - iK)[:, 0]
    dxi = num / (1.0 - a * rf * Af * V ** 2)
    # N = Fz + J + Af P,  J = rf Af (V^2 xi' + j w V (2 xi - uz))
    N = jvec + rf * Af * V ** 2 * dxi
    N[:, iF] += 1.0
    N[:, iP] += Af
    return xi, dxi, N


def wall_axial_force(p: LineProperties, V: float, omega: np.ndarray, S: np.ndarray) -> np.ndarray:
    """The wall's axial force ``N = Fz + J + Af P`` [N] of local states ``S`` ``(n, 14)``.

    With flow the state's ``Fz`` is the total force less the momentum flux
    ``J`` (module docstring), so ``N`` is not ``Fz + Af P`` as at rest.
    """
    N = _axial_rows(p, V, omega)[2]
    return np.einsum("ni,ni->n", N, S)


def _blocks(curvature: float):
    """The decoupled blocks of ``A``: a straight line's four, a bend's two."""
    return (IN_PLANE, OUT_OF_PLANE) if curvature != 0.0 else tuple(BLOCKS.values())


def _scaled_blocks(p: LineProperties, A: np.ndarray, h: float, curvature: float = 0.0):
    """``D^-1 A D h`` per decoupled block, with the block's scales ``d``."""
    d = state_scales(p, abs(h))
    As = A * (d[None, :] / d[:, None]) * h
    for idx in _blocks(curvature):
        ix = np.array(idx)
        yield ix, As[..., ix[:, None], ix[None, :]], d[ix]


def flow_field_matrices(p: LineProperties, V: float, omega: np.ndarray,
                        lengths: np.ndarray, *, tension: float = 0.0,
                        curvature: float = 0.0) -> np.ndarray:
    """Field matrices ``T(h) = expm(A h)`` with mean flow, shape ``(n, m, 14, 14)``.

    ``expm`` of each decoupled block after a diagonal scaling that makes
    the entries of the order of ``|lambda| h`` (:func:`pipefsi.elements.bend.state_scales`).
    Meant for the solver's pieces (``|lambda| h <= 3``); no growing
    exponential of a whole element is formed.

    Parameters
    ----------
    p : LineProperties
    V : float
        Mean velocity [m/s].
    omega : (n,) array
    lengths : (m,) array
        Lengths [m] (0 allowed).
    tension, curvature : float, optional
        Static effective tension [N] and ``1/R`` of a bend [1/m]
        (:func:`flow_system_matrix`); a bend's ``T(h)`` runs from the frame at
        the piece's start to the frame at its end.
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=complex))
    L = np.atleast_1d(np.asarray(lengths, dtype=float))
    n, m = omega.shape[0], L.shape[0]
    A = flow_system_matrix(p, V, omega, tension=tension, curvature=curvature)
    T = np.zeros((n, m, N_STATE, N_STATE), dtype=complex)
    for j, h in enumerate(L):
        if h == 0.0:
            T[:, j] = np.eye(N_STATE)
            continue
        for ix, Ab, d in _scaled_blocks(p, A, h, curvature):
            T[:, j, ix[:, None], ix[None, :]] = expm_batch(Ab) * (d[None, :, None] / d[None, None, :])
    return T


def flow_max_wavenumber(p: LineProperties, V: float, omega_max: float, *,
                        tension: float = 0.0, curvature: float = 0.0) -> float:
    """A bound on ``|lambda|`` [1/m] of ``A(omega)`` for ``|omega| <= omega_max``.

    The eigenvalues on 33 real frequencies from 0 to ``omega_max`` and on
    as many imaginary ones (the contours of the eigensolver leave the real
    axis), times 1.05.  With flow ``|lambda|`` does not vanish at
    ``omega = 0``: there ``lambda = +-j V sqrt(rho_f Af / EI)`` (static
    buckling under the centrifugal load), and with a static effective
    tension ``T_e`` ``lambda^2 = (T_e - rho_f Af V^2) / EI``; a bend
    (``curvature`` [1/m]) adds its ``kappa``.
    """
    wm = max(float(omega_max), 1e-12)
    w = np.concatenate([np.linspace(0.0, wm, 33), 1j * np.linspace(0.0, wm, 9)[1:],
                        bound_frequencies(p, wm)[1:]])   # a viscoelastic wall: the arc too
    A = flow_system_matrix(p, V, w, tension=tension, curvature=curvature)
    lam = 0.0
    for _, Ab, _ in _scaled_blocks(p, A, 1.0, curvature):
        lam = max(lam, float(np.abs(np.linalg.eigvals(Ab)).max()))
    return 1.05 * lam


def _logdet(M: np.ndarray) -> np.ndarray:
    sign, logabs = np.linalg.slogdet(M)
    return logabs + 1j * np.angle(sign)


def general_stiffness_from_transfer(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """End stiffness and ``log det T12`` of a piece from its field matrix, without symmetry.

    Parameters
    ----------
    T : (..., 2k, 2k) complex
        Field matrix in end order ``(q, g)`` (:func:`pipefsi.elements.stiffness.to_end_order`).

    Returns
    -------
    K : (..., 2k, 2k) complex
        ``[[T12^-1 T11, -T12^-1], [T21 - T22 T12^-1 T11, T22 T12^-1]]``,
        so that ``[-g(0); g(h)] = K [q(0); q(h)]``.
    logdet : (...,) complex
    """
    k = T.shape[-1] // 2
    T11, T12, T21, T22 = T[..., :k, :k], T[..., :k, k:], T[..., k:, :k], T[..., k:, k:]
    iT12 = np.linalg.inv(T12)
    K = np.empty(T.shape, dtype=complex)
    K11 = iT12 @ T11
    K22 = T22 @ iT12
    K[..., :k, :k] = K11
    K[..., :k, k:] = -iT12
    K[..., k:, :k] = T21 - T22 @ K11
    K[..., k:, k:] = K22
    return K, _logdet(T12)


def general_join(KA: np.ndarray, KB: np.ndarray, *, count: bool = False):
    """Two segments end to end, their common end condensed (no symmetry assumed).

    As :func:`pipefsi.elements.stiffness.join`, with ``K21 = -b21 P^-1 a21``
    instead of the transpose of ``K12``.  ``count`` gives the negative
    eigenvalues of the symmetrised pivot, meaningful where the pivot is real
    symmetric (``omega = 0``).
    """
    k = KA.shape[-1] // 2
    a11, a12, a21, a22 = KA[..., :k, :k], KA[..., :k, k:], KA[..., k:, :k], KA[..., k:, k:]
    b11, b12, b21, b22 = KB[..., :k, :k], KB[..., :k, k:], KB[..., k:, :k], KB[..., k:, k:]
    pivot = a22 + b11
    X = np.linalg.solve(pivot, np.concatenate([a21, b12], axis=-1))
    XA, XB = X[..., :k], X[..., k:]
    K = np.empty(KA.shape, dtype=complex)
    K[..., :k, :k] = a11 - a12 @ XA
    K[..., :k, k:] = -a12 @ XB
    K[..., k:, :k] = -b21 @ XA
    K[..., k:, k:] = b22 - b21 @ XB
    if count:
        return K, _logdet(pivot), negative_count(pivot)
    return K, _logdet(pivot)


def momentum_flux_rows(p: LineProperties, V: float, omega: np.ndarray, *,
                       tension: float = 0.0, curvature: float = 0.0) -> np.ndarray:
    """The momentum flux ``J`` (x, y, z) as rows over the local 14-state, ``(n, 3, 14)``.

    ``J_lateral = beta (j omega u + V u')`` with ``u'`` from the field
    equations (with the static effective tension ``tension`` [N] in them; in
    a bend, ``curvature`` [1/m], the global derivative ``ux' + kappa uz``: the
    liquid's velocity at a section follows the deformed tangent there),
    ``J_axial = N - Fz - Af P`` (module docstring).
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=complex))
    A = flow_system_matrix(p, V, omega, tension=tension, curvature=curvature)
    beta = p.rho_f * p.Af * V
    out = np.zeros((omega.shape[0], 3, N_STATE), dtype=complex)
    for k, name in ((0, "lateral_x"), (1, "lateral_y")):
        iu = BLOCKS[name][0]
        out[:, k] = V * beta * A[:, iu]
        out[:, k, iu] += 1j * omega * beta
    if curvature != 0.0:                # the turning frame's part of ux': ux' + kappa uz
        out[:, 0, BLOCKS["axial"][0]] += V * beta * curvature
    iu, iz, iF, iP = BLOCKS["axial"]
    out[:, 2] = _axial_rows(p, V, omega)[2]
    out[:, 2, iF] -= 1.0
    out[:, 2, iP] -= p.Af
    return out


def outlet_stiffness(p: LineProperties, V: float, omega: np.ndarray, K: np.ndarray,
                     end: int, *, tension: float = 0.0, curvature: float = 0.0) -> np.ndarray:
    """End stiffness with the forces of one end taken as the total force ``F + J``.

    At an outlet -- a line end where the liquid leaves the network as a free
    jet -- the jet carries its momentum flux ``J`` away, so the node balance
    there is on the total force ``F_wall - P Af e`` rather than on the
    element's ``F`` (docs/flow.md#ends).  With ``J = Jq q + Jg g`` at that
    end, the force rows of ``K`` become ``(I + Jg) g + Jq q``.

    Parameters
    ----------
    p : LineProperties
    V : float
        Mean velocity [m/s].
    omega : (n,) complex
    K : (n, k, 14, 14) complex
        Local end stiffness (:func:`flow_stiffness`).
    end : {0, 1}
        The outlet: the segment's start (0) or end (1).
    tension, curvature : float, optional
        Static effective tension [N] and ``1/R`` of a bend [1/m]
        (:func:`flow_system_matrix`).

    Returns
    -------
    (n, k, 14, 14) complex
    """
    J = momentum_flux_rows(p, V, omega, tension=tension, curvature=curvature)             # (n, 3, 14) state
    s = END_SIGN
    Je = J[:, :, END_ORDER] * s[None, None, :]                       # on (q, g) of one end
    Jq, Jg = Je[:, :, :7], Je[:, :, 7:]                              # (n, 3, 7)
    out = K.copy()
    if end == 1:
        g = K[:, :, 7:14, :]                                         # g(l) = K_2* [q0; ql]
        out[:, :, 7:10, :] += np.einsum("nik,nmkj->nmij", Jg, g)
        out[:, :, 7:10, 7:14] += Jq[:, None]
    else:
        mg = K[:, :, 0:7, :]                                         # -g(0) = K_1* [q0; ql]
        out[:, :, 0:3, :] += np.einsum("nik,nmkj->nmij", Jg, mg)
        out[:, :, 0:3, 0:7] -= Jq[:, None]
    return out


def flow_stiffness(p: LineProperties, V: float, omega: np.ndarray, lengths: np.ndarray,
                   kmax: float, *, count: bool = False, tension: float = 0.0,
                   curvature: float = 0.0):
    """End stiffness ``(n, k, 14, 14)`` and ``log det T12`` of segments with mean flow.

    Pieces of ``l / 2^m`` with ``kmax h <= 3`` (:func:`pipefsi.elements.stiffness.doublings`),
    their stiffness from the field matrix (:func:`general_stiffness_from_transfer`),
    then ``m`` halving joins (:func:`general_join`).  With ``count`` also the
    clamped-end counts (meaningful at ``omega = 0`` only, where ``K`` is real
    symmetric; at every real ``omega`` of an undamped line without flow,
    ``V = 0``, whose ``K`` is real symmetric there).  ``tension``, ``curvature``: the static
    effective tension [N] and ``1/R`` of a bend [1/m] (:func:`flow_system_matrix`).
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=complex))
    L = np.atleast_1d(np.asarray(lengths, dtype=float))
    ms = np.array([doublings(kmax, float(x)) for x in L], dtype=int)
    T = flow_field_matrices(p, V, omega, L / 2.0 ** ms, tension=tension, curvature=curvature)
    s = END_SIGN
    Te = T[..., END_ORDER[:, None], END_ORDER[None, :]] * (s[:, None] * s[None, :])
    K, ld = general_stiffness_from_transfer(Te)
    ld = ld * 2.0 ** ms
    J0 = np.zeros(ld.shape, dtype=np.int64) if count else None
    for j in range(int(ms.max(initial=0))):
        sel = np.flatnonzero(ms > j)
        Kj = K[:, sel]
        res = general_join(Kj, Kj, count=count)
        K[:, sel] = res[0]
        mult = 2 ** (ms[sel] - 1 - j)
        ld[:, sel] += res[1] * mult
        if count:
            J0[:, sel] += res[2] * mult
    return (K, ld, J0) if count else (K, ld)
