"""Naive baselines for the benchmark: what a direct port of the seed's method does.

Written from docs/theory.md, independently of pipefsi's solver code:

* :func:`system_matrix` -- the 14x14 ``A(omega)`` of ``dS/dz = A S`` (docs/theory.md
  #field-equations, laminar friction #damping-and-friction), typed in from the field equations.
  Only the per-length section coefficients (areas, Lame compliance, complex
  moduli, Cowper's shear coefficient) are taken from
  :func:`pipefsi.elements.straight.line_properties`.
* field matrices by ``scipy.linalg.expm(A L)`` (no closed form), rotated to the
  global frame with a local frame of our own;
* :func:`tmm_frf` -- the transfer-matrix method of the seed (Zhao, Zhang & Ji
  2016): per frequency, a Python loop over the chain multiplying field and
  point matrices, the 7 boundary conditions of the far end, a dense 7x7
  solve.  Accurate only while ``exp(|lambda| L)`` stays small (docs/theory.md
  #numerical-method);
* :func:`dense_frf` -- the same relations assembled, per frequency, into one
  dense global system over short sub-segments (``|lambda| h <= 3``) and
  solved by ``numpy.linalg.solve``: accurate at any frequency, cost cubic in
  the model size.

Both handle chains: element ``i`` runs from node ``i`` to node ``i + 1`` (the
seed's System 1 and :func:`models.chain`).  Point components at nodes:
springs, dampers, masses with rotary inertia, accumulators; ends fixed or free
per DOF, closed, open or with an accumulator.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sl
import scipy.special as ss

from pipefsi.elements.straight import line_properties
from pipefsi.model import Model, Pipe

__all__ = ["system_matrix", "tmm_frf", "dense_frf", "chain_order"]

# state layout (docs/theory.md#state-vector-and-signs)
UX, UY, UZ, RX, RY, RZ, FX, FY, FZ, MX, MY, MZ, P, Z = range(14)
_DOF = {"ux": 0, "uy": 1, "uz": 2, "rx": 3, "ry": 4, "rz": 5}
_FORCE = {"fx": 0, "fy": 1, "fz": 2, "mx": 3, "my": 4, "mz": 5}


_PROPS: dict = {}


def _props(section, fluid):
    key = (id(section), id(fluid))
    if key not in _PROPS:
        _PROPS[key] = (section, fluid, line_properties(section, fluid))
    return _PROPS[key][2]


def system_matrix(section, fluid, omega: complex) -> np.ndarray:
    """Local ``A(omega)`` (14x14) from the field equations of docs/theory.md#field-equations."""
    p = _props(section, fluid)
    w2 = omega * omega
    A = np.zeros((14, 14), dtype=complex)
    # lateral x-z: ux' = ry + Fx/kGA, ry' = My/EI, Fx' = -w2 m ux, My' = -Fx - w2 r ry
    A[UX, RY] = 1.0
    A[UX, FX] = 1.0 / p.kGA
    A[RY, MY] = 1.0 / p.EI
    A[FX, UX] = -w2 * p.m
    A[MY, FX] = -1.0
    A[MY, RY] = -w2 * p.r
    # lateral y-z: uy' = -rx + Fy/kGA, rx' = Mx/EI, Fy' = -w2 m uy, Mx' = Fy - w2 r rx
    A[UY, RX] = -1.0
    A[UY, FY] = 1.0 / p.kGA
    A[RX, MX] = 1.0 / p.EI
    A[FY, UY] = -w2 * p.m
    A[MX, FY] = 1.0
    A[MX, RX] = -w2 * p.r
    # torsion: rz' = Mz/GJ, Mz' = -w2 rho J rz
    A[RZ, MZ] = 1.0 / p.GJ
    A[MZ, RZ] = -w2 * p.rhoJ
    # axial: N = Fz + Af P, w = uz + zeta/Af
    #   uz' = N/EA - alpha P;  w' = (alpha/Af) N - P/Ke;  zeta' = Af (w' - uz')
    #   Fz' = -w2 (rho_t At uz + rho_f Af w);  P' = w2 (rho_f uz + rho_v zeta/Af)
    Af = p.Af
    # uz' in terms of (Fz, P)
    A[UZ, FZ] = 1.0 / p.EA
    A[UZ, P] = Af / p.EA - p.alpha
    wz_F = p.alpha / Af
    wz_P = p.alpha - p.inv_Ke            # (alpha/Af) Af P - P/Ke
    A[Z, FZ] = Af * (wz_F - 1.0 / p.EA)
    A[Z, P] = Af * (wz_P - (Af / p.EA - p.alpha))
    # Fz' = -w2 (rho_t At uz + rho_f Af (uz + zeta/Af))
    A[FZ, UZ] = -w2 * (p.rho_t_At + p.rho_f * Af)
    A[FZ, Z] = -w2 * p.rho_f
    rho_v = p.rho_f
    if p.nu_kin > 0 and omega != 0:
        k = p.Ri * np.sqrt(-1j * omega / p.nu_kin)
        rho_v = p.rho_f / (1.0 - 2.0 * ss.jv(1, k) / (k * ss.jv(0, k)))
    A[P, UZ] = w2 * p.rho_f
    A[P, Z] = w2 * rho_v / Af
    return A


def _frame(axis: np.ndarray) -> np.ndarray:
    """14x14 local -> global rotation (own choice of ex: round sections are isotropic)."""
    ez = axis / np.linalg.norm(axis)
    helper = np.array([0.0, 0.0, 1.0]) if abs(ez[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    ex = np.cross(helper, ez)
    ex /= np.linalg.norm(ex)
    ey = np.cross(ez, ex)
    R = np.column_stack([ex, ey, ez])
    Q = np.eye(14)
    for k in range(4):
        Q[3 * k:3 * k + 3, 3 * k:3 * k + 3] = R
    return Q


def chain_order(model: Model) -> list[str]:
    """Node names along the chain; raises if element i does not join node i to i+1."""
    names = [nd.name for nd in model.nodes]
    for i, el in enumerate(model.elements):
        if not isinstance(el, Pipe) or el.start != names[i] or el.end != names[i + 1]:
            raise ValueError("naive baselines handle chains of pipes in node order only")
    return names


def _point(nd, fluid, omega: complex) -> tuple[np.ndarray, complex]:
    """External force law ``f = Kp u`` (6x6 on u, theta) and ``zeta_out = y P``."""
    Kp = np.zeros((6, 6), dtype=complex)
    for i in range(3):
        Kp[i, i] += omega ** 2 * nd.total_mass
    Kp[3:, 3:] += omega ** 2 * np.asarray(nd.inertia, dtype=float)
    for dof, k in nd.springs.items():
        Kp[_DOF[dof], _DOF[dof]] -= k
    for dof, c in nd.dampers.items():
        Kp[_DOF[dof], _DOF[dof]] -= 1j * omega * c
    y = 0.0
    acc = nd.accumulator
    if acc is not None:
        # Za = Rn + j w Ln + 1/(j w Ca), zeta_out = P / (j w Za)   (docs/theory.md#point-components)
        Ca = acc.precharge_volume * (acc.precharge_pressure / acc.mean_pressure) ** (
            1.0 / acc.polytropic_index) / (acc.polytropic_index * acc.mean_pressure)
        Ln = acc.inertance(fluid)
        Rn = acc.resistance(fluid)
        y = 1.0 / (1j * omega * Rn - omega ** 2 * Ln + 1.0 / Ca)
    return Kp, y


def _point_matrix(nd, fluid, omega):
    """S_right = Pm S_left (+ excitation): F_right = F_left - f, zeta_right = zeta_left - zeta_out."""
    Kp, y = _point(nd, fluid, omega)
    Pm = np.eye(14, dtype=complex)
    Pm[6:12, 0:6] -= Kp
    Pm[Z, P] -= y
    return Pm


def _start_basis(nd, fluid, omega):
    """S0 = B x, x in C^7, satisfying the first node's relations (no element before it)."""
    Kp, y = _point(nd, fluid, omega)
    B = np.zeros((14, 7), dtype=complex)
    for i, dof in enumerate(("ux", "uy", "uz", "rx", "ry", "rz")):
        if dof in nd.fixed:
            B[6 + i, i] = 1.0          # unknown reaction, u_i = 0
        else:
            B[i, i] = 1.0              # unknown displacement; F(0) + f = 0
    # F(0) = -f = -Kp u  for free DOFs (fixed DOFs: u = 0 so Kp u has no effect)
    free = [i for i, d in enumerate(("ux", "uy", "uz", "rx", "ry", "rz")) if d not in nd.fixed]
    for i in free:
        B[6 + i, :] += -(Kp[i, :] @ B[0:6, :])
    if nd.fluid == "open":
        B[Z, 6] = 1.0                  # P = 0, zeta unknown
    else:
        B[P, 6] = 1.0                  # -zeta(0) - zeta_out = 0
        B[Z, 6] = -y
    return B


def _end_rows(nd, fluid, omega):
    """7 rows ``E S = 0`` of the last node (no element after it)."""
    Kp, y = _point(nd, fluid, omega)
    E = np.zeros((7, 14), dtype=complex)
    for i, dof in enumerate(("ux", "uy", "uz", "rx", "ry", "rz")):
        if dof in nd.fixed:
            E[i, i] = 1.0
        else:                          # -F(l) + f = 0
            E[i, 6 + i] = -1.0
            E[i, 0:6] += Kp[i, :]
    if nd.fluid == "open":
        E[6, P] = 1.0
    else:                              # zeta(l) - zeta_out = 0
        E[6, Z] = 1.0
        E[6, P] = -y
    return E


def _excitation(excite: str):
    node, dof = excite.split(":")
    return node, _FORCE[dof]


_FRAMES: dict = {}


def _field(model, el, omega, length):
    key = (id(model), el.name)
    if key not in _FRAMES:
        _FRAMES[key] = (model, _frame(model.axis(el.name)))
    Q = _FRAMES[key][1]
    A = system_matrix(el.section, model.fluid, omega)
    return Q @ sl.expm(A * length) @ Q.T


def tmm_frf(model: Model, f: np.ndarray, excite: str, respond: list[str]) -> dict[str, np.ndarray]:
    """Transfer-matrix FRF (the seed's method): a Python loop over frequencies.

    ``excite`` ``NODE:fx..mz`` (unit force/moment), ``respond`` ``NODE:ux..rz``
    or ``NODE:p``.  Returns one complex array per response.
    """
    names = chain_order(model)
    nodes = [model.node(n) for n in names]
    exc_node, exc_i = _excitation(excite)
    lengths = [model.length(el.name) for el in model.elements]
    out = {r: np.zeros(len(f), dtype=complex) for r in respond}
    for k, fk in enumerate(f):
        w = 2 * math.pi * fk
        B = _start_basis(nodes[0], model.fluid, w)      # S = B x + s
        s = np.zeros(14, dtype=complex)
        if names[0] == exc_node:
            s[6 + exc_i] -= 1.0                          # F(0) + f + f_ext = 0
        states = [(B.copy(), s.copy())]
        for i, el in enumerate(model.elements):
            T = _field(model, el, w, lengths[i])
            B, s = T @ B, T @ s
            nd = nodes[i + 1]
            if i + 1 < len(nodes) - 1:
                Pm = _point_matrix(nd, model.fluid, w)
                B, s = Pm @ B, Pm @ s
                if nd.name == exc_node:
                    s[6 + exc_i] -= 1.0
                states.append((B.copy(), s.copy()))
            else:
                states.append((B.copy(), s.copy()))
        E = _end_rows(nodes[-1], model.fluid, w)
        rhs = -(E @ s)
        if nodes[-1].name == exc_node:
            rhs[exc_i] -= 1.0                            # -F + f + f_ext = 0
        M = E @ B
        # equilibrate rows and columns (units differ by 1e12; MATLAB's backslash
        # would warn, not fail)
        with np.errstate(all="ignore"):
            r = 1.0 / np.max(np.abs(M), axis=1)
            c = 1.0 / np.max(np.abs(M * r[:, None]), axis=0)
        try:
            x = c * np.linalg.solve(M * r[:, None] * c[None, :], rhs * r)
        except np.linalg.LinAlgError:      # the product has lost every digit (overflow)
            for q in respond:
                out[q][k] = np.nan
            continue
        for r in respond:
            node, q = r.split(":")
            Bn, sn = states[names.index(node)]
            S = Bn @ x + sn
            out[r][k] = S[P] if q == "p" else S[_DOF[q]]
    return out


def _pieces(model, el, omega_max):
    A = system_matrix(el.section, model.fluid, omega_max)
    kmax = float(np.max(np.abs(np.linalg.eigvals(A))))
    return max(1, int(math.ceil(kmax * model.length(el.name) / 3.0)))


def dense_frf(model: Model, f: np.ndarray, excite: str, respond: list[str]) -> dict[str, np.ndarray]:
    """Dense global system per frequency (sub-segments with ``|lambda| h <= 3``).

    Unknowns: the state after the first node, after every sub-segment and
    after every point; rows: the first node's 7 relations, ``S+ - T S = 0``
    per sub-segment, ``S+ - Pm S = f`` per node, the last node's 7 rows.
    Columns and rows are scaled by constant state scales so that partial
    pivoting sees comparable magnitudes.  Cost ``O(n^3)`` per frequency.
    """
    names = chain_order(model)
    nodes = [model.node(n) for n in names]
    exc_node, exc_i = _excitation(excite)
    wmax = 2 * math.pi * float(np.max(f))
    pieces = [_pieces(model, el, wmax) for el in model.elements]
    # stations: 0 = after node 0; then per element its pieces, then its end node
    n_st = 1 + sum(pieces) + (len(nodes) - 2)
    node_station = {names[0]: 0}
    st = 0
    for i, el in enumerate(model.elements):
        st += pieces[i]
        if i + 1 < len(nodes) - 1:
            st += 1
            node_station[names[i + 1]] = st      # the state right of the node
        else:
            node_station[names[i + 1]] = st
    assert st == n_st - 1
    el0 = model.elements[0]
    p0 = _props(el0.section, model.fluid)
    h = model.length(el0.name) / pieces[0]
    EI = abs(p0.EI)
    Fs = EI / h ** 3
    d = np.array([1.0] * 3 + [1.0 / h] * 3 + [Fs] * 3 + [EI / h ** 2] * 3 + [Fs / p0.Af, p0.Af])
    n = 14 * n_st
    out = {r: np.zeros(len(f), dtype=complex) for r in respond}
    for k, fk in enumerate(f):
        w = 2 * math.pi * fk
        G = np.zeros((n, n), dtype=complex)
        b = np.zeros(n, dtype=complex)
        row = 0
        # first node: S0 = B x  <=>  C S0 = 0 with C the 7 complementary rows
        B = _start_basis(nodes[0], model.fluid, w)
        Cq = sl.null_space(B.conj().T).conj().T          # 7 x 14, C B = 0
        G[row:row + 7, 0:14] = Cq
        if names[0] == exc_node:
            s = np.zeros(14, dtype=complex)
            s[6 + exc_i] = -1.0
            b[row:row + 7] = Cq @ s
        row += 7
        st = 0
        for i, el in enumerate(model.elements):
            T = _field(model, el, w, model.length(el.name) / pieces[i])
            for _ in range(pieces[i]):
                G[row:row + 14, 14 * (st + 1):14 * (st + 2)] = np.eye(14)
                G[row:row + 14, 14 * st:14 * (st + 1)] = -T
                row += 14
                st += 1
            if i + 1 < len(nodes) - 1:
                nd = nodes[i + 1]
                Pm = _point_matrix(nd, model.fluid, w)
                G[row:row + 14, 14 * (st + 1):14 * (st + 2)] = np.eye(14)
                G[row:row + 14, 14 * st:14 * (st + 1)] = -Pm
                if nd.name == exc_node:
                    b[row + 6 + exc_i] = -1.0
                row += 14
                st += 1
        E = _end_rows(nodes[-1], model.fluid, w)
        G[row:row + 7, 14 * st:14 * (st + 1)] = E
        if nodes[-1].name == exc_node:
            b[row + exc_i] = -1.0
        row += 7
        assert row == n
        # scaling: unknowns x = D y (D per component), rows normalised by their max
        Dcol = np.tile(d, n_st)
        Gs = G * Dcol[None, :]
        rs = np.max(np.abs(Gs), axis=1)
        y = np.linalg.solve(Gs / rs[:, None], b / rs)
        S = (y * Dcol).reshape(n_st, 14)
        for r in respond:
            node, q = r.split(":")
            Sn = S[node_station[node]]
            out[r][k] = Sn[P] if q == "p" else Sn[_DOF[q]]
    return out
