"""Oracle: the field matrix ``A(omega)`` of a bend with mean flow, from the balances.

Independent of :mod:`pipefsi.elements.flow`: the linearised equations of wall
and liquid about the membrane steady state are written one balance at a
time, as linear forms in the local derivatives of the 14-state, six
auxiliary unknowns and the state itself, and the 20 x 20 system is solved
for the derivatives.  Nothing is eliminated by hand: the steady wall tension
``T0 = p0 Af + rho_f Af V^2`` and the static pressure ``p0`` are kept, and
their terms cancel (or not) in the solve.

Frame and notation (docs/flow.md#bends): the local frame turns about ``ey``
with ``Omega = (0, kappa, 0)``; the global derivative of a vector ``v`` is
``g(v) = v' + Omega x v``.  Auxiliary unknowns: the wall shears ``Qx, Qy``,
the wall's axial force ``N``, the liquid's axial strain ``eps_f`` and the
derivatives ``N'`` and ``eps_f'``.

The balances (first order in the perturbation; ``tau`` the deformed tangent,
``dtau = (g(u)_x, g(u)_y, 0)``):

* strains of the wall: ``g(u) - theta x ez = (Qx/kGA, Qy/kGA, N/EA - alpha P)``,
  ``g(theta) = (Mx/EI, My/EI, Mz/GJ)``;
* the liquid at a moving section (Eulerian): relative mass flux
  ``j w rho_f zeta``, relative speed ``j w zeta/Af + V eps_f``, velocity
  ``j w u + V dtau + (relative speed) ez``; momentum flux ``J`` = mass flux
  times velocity;
* the force state: ``F = T0 dtau + (Qx, Qy, N) - p0 Af dtau - P Af ez - J``;
* continuity ``eps_f = (alpha/Af) N - P/Ke`` and its derivative;
* the liquid's axial momentum ``rho_f (-w^2 xi + 2 j w V eps_f + V^2 eps_f')
  = -P' + f`` (``xi = uz + zeta/Af``; the tangential acceleration of a
  particle, projected on the tangent where it is);
* the wall's axial balance ``g(F_wall)_z - f_z = -w^2 rho_t At uz``, with the
  liquid's steady normal load ``(p0 Af + gamma) kappa`` on the tilted normal
  (``n_z = -dtau_x``) and the friction ``Af f``;
* the momentum of wall and liquid between moving sections,
  ``g(F) = j w (j w m_wall u + liquid momentum)``;
* ``zeta' = Af (eps_f + kappa ux - uz')``;
* moments ``g(M) + ez x F = (j w u) x (beta ez) - w^2 (r rx, r ry, rho J rz)``.
"""

from __future__ import annotations

import numpy as np

_N_UNK = 20           # 14 derivatives, Qx, Qy, N, eps_f, N', eps_f'
_QX, _QY, _N, _EPS, _DN, _DEPS = range(14, 20)


def _form(n: int = _N_UNK + 14) -> np.ndarray:
    return np.zeros(n, dtype=complex)


def bend_flow_matrix(p, V: float, omega: complex, kappa: float, p0: float = 0.0,
                     rho_v: complex | None = None) -> np.ndarray:
    """``A`` (14, 14) of ``S' = A S`` of a bend with flow, from the balances.

    Parameters
    ----------
    p : LineProperties
        (:func:`pipefsi.elements.straight.line_properties`; its moduli at
        ``omega`` by ``p.at``.)
    V : float
        Mean velocity [m/s].
    omega : complex
        [rad/s].
    kappa : float
        ``1/R`` [1/m].
    p0 : float
        Static pressure [Pa] (its terms must cancel).
    rho_v : complex, optional
        The liquid's effective (Womersley) density; default ``rho_f``, no friction.
    """
    q = p.at(np.array([omega]))
    g = lambda x: complex(np.atleast_1d(x)[0])
    EA, EI, kGA, GJ, al, iK = (g(q.EA), g(q.EI), g(q.kGA), g(q.GJ), g(q.alpha), g(q.inv_Ke))
    rho, Af = p.rho_f, p.Af
    rv = rho if rho_v is None else rho_v
    jw = 1j * omega
    beta = rho * Af * V
    gam = beta * V
    T0 = p0 * Af + gam

    def unk(i):
        f = _form()
        f[i] = 1.0
        return f

    def st(i):
        return unk(_N_UNK + i)
    dS = [unk(i) for i in range(14)]
    S = [st(i) for i in range(14)]
    vec = lambda a, b, c: np.array([a, b, c])
    u, du = vec(*S[0:3]), vec(*dS[0:3])
    th, dth = vec(*S[3:6]), vec(*dS[3:6])
    F, dF = vec(*S[6:9]), vec(*dS[6:9])
    M, dM = vec(*S[9:12]), vec(*dS[9:12])
    P, dP, zeta, dzeta = S[12], dS[12], S[13], dS[13]
    Qx, Qy, N, eps, dN, deps = (unk(i) for i in (_QX, _QY, _N, _EPS, _DN, _DEPS))
    zero = _form()

    def om_x(v):                                    # Omega x v, Omega = (0, kappa, 0)
        return vec(kappa * v[2], zero, -kappa * v[0])

    def ez_x(v):                                    # ez x v
        return vec(-v[1], v[0], zero)
    gu, gth, gF, gM = du + om_x(u), dth + om_x(th), dF + om_x(F), dM + om_x(M)
    dtau = vec(gu[0], gu[1], zero)
    xi = u[2] + zeta / Af
    f_fr = omega ** 2 * (rv - rho) * zeta / Af
    eqs = []
    # strains of the wall: g(u) - theta x ez, g(theta)
    th_x_ez = vec(th[1], -th[0], zero)
    Gam = gu - th_x_ez
    eqs += [Gam[0] - Qx / kGA, Gam[1] - Qy / kGA, Gam[2] - (N / EA - al * P)]
    eqs += [gth[0] - M[0] / EI, gth[1] - M[1] / EI, gth[2] - M[2] / GJ]
    # the liquid at the moving section
    mdot = jw * rho * zeta
    c_rel = jw * zeta / Af + V * eps
    v_pert = jw * u + V * dtau + vec(zero, zero, c_rel)
    J = vec(zero, zero, mdot * V) + beta * v_pert
    F_wall = T0 * dtau + vec(Qx, Qy, N)
    F_def = F_wall - (p0 * Af * dtau + vec(zero, zero, Af * P)) - J
    eqs += list(F - F_def)
    # continuity and its derivative
    eqs += [eps - (al / Af * N - iK * P), deps - (al / Af * dN - iK * dP)]
    # the liquid's axial momentum
    eqs += [rho * (-omega ** 2 * xi + 2 * jw * V * eps + V ** 2 * deps) + dP - f_fr]
    # the wall's axial balance: the liquid's steady normal load on the tilted normal
    f_wall_z = -(p0 * Af + gam) * kappa * dtau[0] + Af * f_fr
    gFw_z = dN - kappa * F_wall[0]                  # (Omega x F_wall)_z = -kappa F_wall_x
    eqs += [gFw_z - f_wall_z + omega ** 2 * p.rho_t_At * u[2]]
    # momentum of wall and liquid between moving sections
    m_liq = -rho * dzeta                            # change of the liquid mass per length
    liq = vec(zero, zero, m_liq * V) + rho * Af * v_pert
    m_wall = p.m - rho * Af
    wall = vec(m_wall * u[0], m_wall * u[1], p.rho_t_At * u[2])
    eqs += list(gF - (jw * jw * wall + jw * liq))
    # zeta = Af (xi - uz)
    eqs += [dzeta - Af * (eps + kappa * u[0] - du[2])]
    # moments
    inertia = -omega ** 2 * vec(p.r * th[0], p.r * th[1], p.rhoJ * th[2])
    ju = jw * u
    u_x_beta_ez = vec(ju[1] * beta, -ju[0] * beta, zero)
    eqs += list(gM + ez_x(F) - (u_x_beta_ez + inertia))
    E = np.array(eqs)
    assert E.shape == (_N_UNK, _N_UNK + 14)
    X = -np.linalg.solve(E[:, :_N_UNK], E[:, _N_UNK:])
    return X[:14]
