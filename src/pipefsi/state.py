"""The 14-component state vector and its sign conventions (single source of truth).

At any cross-section of a line the state holds 14 complex amplitudes of the
harmonic motion ``x(t) = Re[x exp(+j omega t)]``:

=====  ========  =====================================================  =====
index  name      meaning                                                unit
=====  ========  =====================================================  =====
0-2    ux uy uz  wall displacement                                      m
3-5    rx ry rz  wall rotation (theta)                                  rad
6-8    Fx Fy Fz  total internal force, wall + liquid                    N
9-11   Mx My Mz  internal moment                                        N m
12     P         pressure                                               Pa
13     zeta      liquid volume displaced relative to the wall,          m^3
                 ``Af (w - u.e)``, positive along the element axis
=====  ========  =====================================================  =====

Conventions
-----------
* Internal force and moment at a section are what the downstream part
  (larger local ``z``) exerts on the upstream part.
* The force is the **total** force ``F = F_wall - P Af e``; the wall's axial
  force is ``N = Fz_local + P Af``.  With it, ``u, theta, F, M, zeta`` are
  continuous across massless rigid elbows, reducers and orifice bodies, and
  the pressure-area (junction-coupling) forces need no special terms.
* In an element with a mean flow (docs/flow.md) the force is the total
  force **less the momentum flux** ``J`` through the section relative to
  the wall, ``F = F_wall - P Af e - J``; so the node rules below are the
  momentum balance of a massless node, unchanged where lines with and
  without flow meet; at an outlet, where the jet takes the flux away, the
  balance is on ``F + J``.  ``zeta`` keeps its meaning (``j omega zeta``
  the volume flow relative to the wall).
* In the model every element end carries its state in the **global** frame;
  an element's field matrix is evaluated in its local frame (``ez`` along the
  axis from its start node to its end node) and rotated with
  :func:`frame_rotation`.
* Node rules (docs/theory.md#point-components): displacements, rotations and pressure are
  equal at all ends meeting at a node; ``sum_start F(0) - sum_end F(l) + f = 0``
  (same for moments), ``sum_end zeta(l) - sum_start zeta(0) - zeta_out = 0``,
  with ``f`` the external force on the node and ``zeta_out`` the liquid volume
  leaving the line there.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "N_STATE", "STATE_NAMES", "STATE_UNITS", "U", "THETA", "F", "M", "P", "ZETA",
    "NODE_DOFS", "FORCE_DOFS", "EXCITATION_DOFS", "END_DISPLACEMENTS", "END_FORCES", "END_FORCE_SIGN",
    "N_END", "frame_rotation", "state_rotation", "end_rotation",
]

N_STATE = 14
STATE_NAMES = ("ux", "uy", "uz", "rx", "ry", "rz", "Fx", "Fy", "Fz",
               "Mx", "My", "Mz", "P", "zeta")
STATE_UNITS = ("m", "m", "m", "rad", "rad", "rad", "N", "N", "N",
               "N m", "N m", "N m", "Pa", "m^3")
STATE_LONG_NAMES = (
    "wall displacement x", "wall displacement y", "wall displacement z",
    "wall rotation x", "wall rotation y", "wall rotation z",
    "internal force x (wall + liquid)", "internal force y (wall + liquid)",
    "internal force z (wall + liquid)",
    "internal moment x", "internal moment y", "internal moment z",
    "pressure", "liquid volume displaced relative to the wall",
)

U = slice(0, 3)
THETA = slice(3, 6)
F = slice(6, 9)
M = slice(9, 12)
P = 12
ZETA = 13

#: Node degrees of freedom that can be restrained, sprung or damped (global frame).
NODE_DOFS = ("ux", "uy", "uz", "rx", "ry", "rz")
#: External force and moment components at a node (global frame), in the
#: order of ``F`` and ``M`` of the state: excitations and support reactions.
FORCE_DOFS = ("fx", "fy", "fz", "mx", "my", "mz")
#: Excitations accepted at a node: external force/moment components, the
#: volume flow ``q`` injected from the node into the line (m^3/s) and the
#: pressure ``p`` at an open end.
EXCITATION_DOFS = FORCE_DOFS + ("q", "p")


#: Per element end, the 7 state components that are the end's displacements:
#: ``ux uy uz rx ry rz zeta``.  ``u, theta`` are shared by all ends meeting at
#: a node; each end has its own ``zeta`` (the liquid volumes of the ends
#: balance at the node, and their common pressure is the node's).
END_DISPLACEMENTS = (0, 1, 2, 3, 4, 5, ZETA)
#: Their conjugates, the generalised forces ``g = (F, M, -P)`` of an end.
#: ``(u, F)``, ``(theta, M)`` and ``(zeta, -P)`` are canonical pairs: the
#: field equations are Hamiltonian in them, so end stiffnesses are symmetric
#: and, undamped, decrease with ``omega`` between their poles.
END_FORCES = (6, 7, 8, 9, 10, 11, P)
#: Sign of each of ``END_FORCES`` in ``g``.
END_FORCE_SIGN = np.array([1.0] * 6 + [-1.0])
#: Displacements per element end.
N_END = 7


def frame_rotation(axis: np.ndarray) -> np.ndarray:
    """Rotation matrix of an element's local frame.

    Parameters
    ----------
    axis : (3,) array
        Direction of the element (from its start node to its end node), any
        length > 0.

    Returns
    -------
    R : (3, 3) ndarray
        Orthonormal matrix whose columns are the local axes ``ex, ey, ez``
        expressed in the global frame, so ``v_global = R @ v_local``.
        ``ez`` is the unit axis; ``ex`` is perpendicular to it, taken in the
        plane of ``ez`` and the global axis least aligned with ``ez`` (round
        sections are isotropic, so the choice does not affect results).
    """
    a = [float(v) for v in np.asarray(axis, dtype=float).reshape(3)]
    n = math.hypot(*a)
    if not n > 0 or not math.isfinite(n):
        raise ValueError(f"frame_rotation: the axis {a} has no direction")
    ez = [v / n for v in a]
    k = min(range(3), key=lambda i: abs(ez[i]))      # the global axis least aligned with ez
    ex = [(1.0 if i == k else 0.0) - ez[i] * ez[k] for i in range(3)]
    n = math.hypot(*ex)
    ex = [v / n for v in ex]
    ey = [ez[1] * ex[2] - ez[2] * ex[1],               # ez x ex, in floats (NumPy's
          ez[2] * ex[0] - ez[0] * ex[2],               # calls cost ~20x more on
          ez[0] * ex[1] - ez[1] * ex[0]]               # 3-vectors)
    return np.ascontiguousarray(np.array([ex, ey, ez]).T)


def state_rotation(R: np.ndarray) -> np.ndarray:
    """14x14 matrix mapping a local-frame state to the global frame.

    ``S_global = Q @ S_local`` with ``Q = blockdiag(R, R, R, R, 1, 1)``: the
    four vectors rotate, pressure and ``zeta`` are scalars (``zeta`` keeps the
    sign of its element's axis).

    Parameters
    ----------
    R : (3, 3) ndarray
        Rotation from the local to the global frame.

    Returns
    -------
    (14, 14) ndarray
    """
    Q = np.zeros((N_STATE, N_STATE))
    for k in range(4):
        Q[3 * k:3 * k + 3, 3 * k:3 * k + 3] = R
    Q[P, P] = 1.0
    Q[ZETA, ZETA] = 1.0
    return Q


def end_rotation(R: np.ndarray) -> np.ndarray:
    """7x7 matrix mapping local end displacements ``(u, theta, zeta)`` to the global frame.

    ``q_global = Qe @ q_local`` with ``Qe = blockdiag(R, R, 1)``.

    Parameters
    ----------
    R : (3, 3) ndarray
        Rotation from the local to the global frame.

    Returns
    -------
    (7, 7) ndarray
    """
    Qe = np.zeros((N_END, N_END))
    Qe[0:3, 0:3] = R
    Qe[3:6, 3:6] = R
    Qe[6, 6] = 1.0
    return Qe
