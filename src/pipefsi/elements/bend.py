"""Constant-radius bend filled with a liquid: field equations in the rotating frame.

Local frame at arc length ``s`` (docs/bends.md): ``ez`` the tangent, ``ex``
the principal normal (towards the centre of the arc), ``ey = ez x ex`` the
binormal (normal to the plane of the bend, constant).  The frame turns about
``ey`` at the rate ``kappa = 1/R``: ``d ez/ds = kappa ex``, ``d ex/ds =
-kappa ez``, so a vector ``v`` with local components ``v_l`` has the global
derivative ``v_l' + Omega x v_l`` with ``Omega = (0, kappa, 0)``.

The straight pipe's field equations (:mod:`pipefsi.elements.straight`)
written for vectors hold in any frame; in the rotating frame each of
``u, theta, F, M`` gains ``-Omega x v``, ``Omega x v = kappa (vz, 0, -vx)``:

* in plane:    ``ux' = ry + Fx/kGA - kappa uz``,  ``uz' = N/EA - alpha P + kappa ux``,
  ``Fx' = -w^2 m ux - kappa Fz``,  ``Fz' = -w^2 (rho_t At uz + rho_f Af w) + kappa Fx``,
  ``ry' = k My/EI``,  ``My' = -Fx - w^2 r ry``;
* out of plane: ``rx' = k Mx/EI - kappa rz``,  ``rz' = Mz/GJ + kappa rx``,
  ``Mx' = Fy - w^2 r rx - kappa Mz``,  ``Mz' = -w^2 rho_t J rz + kappa Mx``,
  ``uy' = -rx + Fy/kGA``,  ``Fy' = -w^2 m uy``;
* liquid: ``P'`` and ``zeta'`` as in the straight pipe.  The liquid's axial
  strain ``w' - kappa ux`` and the wall's ``uz' - kappa ux`` carry the same
  curvature term, so ``zeta = Af (w - uz)`` has no curvature term; the
  liquid couples to the curvature through the total force ``F = F_wall - P
  Af ez``, whose derivative holds the pressure on the curved wall ``P Af
  kappa ex`` (the Bourdon force).

``k`` is the flexibility factor (ovalisation) on both bending stiffnesses.
The system matrix ``A(omega)`` is constant along the arc, decouples into an
in-plane block of 8 states and an out-of-plane block of 6 and remains
Hamiltonian in ``(q, g)`` (the added terms are ``-W`` on ``q`` and ``-W`` on
``g`` with ``W`` skew), so end stiffnesses stay symmetric.  The field matrix
of a piece is ``expm(A h)`` of each block (:func:`expm_batch`, the
scaling-and-squaring Pade algorithm of :func:`scipy.linalg.expm`) after a
diagonal scaling that makes the entries of the order of ``|lambda|`` (pieces
have ``|lambda| h <= 3``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..state import N_STATE
from .straight import LineProperties, bound_frequencies, system_matrix

__all__ = ["IN_PLANE", "OUT_OF_PLANE", "BEND_END_BLOCKS", "bend_properties",
           "add_curvature", "bend_system_matrix", "bend_field_matrices", "bend_max_wavenumber",
           "ry_rotation", "expm_batch", "state_scales", "arc_angle",
           "flexibility_characteristic", "flexibility_factor"]

#: State indices of the in-plane block (ux uz ry Fx Fz My P zeta) and the
#: out-of-plane block (uy rx rz Fy Mx Mz).
IN_PLANE = (0, 2, 4, 6, 8, 10, 12, 13)
OUT_OF_PLANE = (1, 3, 5, 7, 9, 11)
#: End displacements of each block (positions among the 7 of an end).
BEND_END_BLOCKS = {4: ((0, 2, 4, 6),), 3: ((1, 3, 5),)}

# the curvature terms: (row, col, sign) of A += sign * kappa at (row, col)
_CURVATURE = ((0, 2, -1.0), (2, 0, 1.0),      # ux' -= k uz,  uz' += k ux
              (3, 5, -1.0), (5, 3, 1.0),      # rx' -= k rz,  rz' += k rx
              (6, 8, -1.0), (8, 6, 1.0),      # Fx' -= k Fz,  Fz' += k Fx
              (9, 11, -1.0), (11, 9, 1.0))    # Mx' -= k Mz,  Mz' += k Mx


def bend_properties(p: LineProperties, flexibility: float) -> LineProperties:
    """The straight coefficients with the bending stiffness divided by ``flexibility``."""
    if flexibility == 1.0:
        return p
    return dataclasses.replace(p, EI=p.EI / flexibility)


def add_curvature(A: np.ndarray, curvature: float) -> np.ndarray:
    """Add the rotating frame's terms ``-Omega x v`` of ``u, theta, F, M`` to ``A`` in place.

    Parameters
    ----------
    A : (n, 14, 14) complex
        A straight line's ``A(omega)`` whose relations hold for the global
        derivatives of the vectors (module docstring).
    curvature : float
        ``1/R`` [1/m].

    Returns
    -------
    (n, 14, 14) complex
        ``A`` itself.
    """
    for i, j, sgn in _CURVATURE:
        A[:, i, j] += sgn * curvature
    return A


def bend_system_matrix(p: LineProperties, curvature: float, omega: np.ndarray) -> np.ndarray:
    """The local ``A(omega)`` of a bend, shape ``(n, 14, 14)``.

    Parameters
    ----------
    p : LineProperties
        Coefficients with the flexibility factor already applied
        (:func:`bend_properties`).
    curvature : float
        ``1/R`` [1/m]; 0 gives the straight pipe.
    omega : (n,) array
        Angular frequencies [rad/s], complex allowed.
    """
    return add_curvature(system_matrix(p, omega), curvature)


# Pade [13/13] coefficients and the 1-norm bound theta_13 of Higham (2005),
# "The scaling and squaring method for the matrix exponential revisited",
# SIAM J. Matrix Anal. Appl. 26(4), Table 2.3 and eq. (2.1): backward error
# below the unit roundoff for ||A||_1 <= theta_13.
_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
           1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
           33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152


def expm_batch(A: np.ndarray) -> np.ndarray:
    """``expm`` of stacked matrices ``(..., k, k)``: scaling and squaring with
    the degree-13 Pade approximant (Higham 2005), vectorised over the stack.

    The algorithm of :func:`scipy.linalg.expm` at its highest degree, in
    batched numpy products and one batched solve; scipy's own routine treats
    a stack matrix by matrix and is ~45 times slower on the solver's stacks
    of 8x8 blocks.  Each matrix gets its own number of squarings ``s`` with
    ``||A / 2^s||_1 <= theta_13``.  Accuracy is tested against mpmath at 40
    digits (tests/test_bends.py).
    """
    A = np.asarray(A, dtype=complex)
    shape = A.shape
    A = A.reshape((-1,) + shape[-2:])
    norm = np.abs(A).sum(axis=-2).max(axis=-1)
    with np.errstate(divide="ignore"):
        sq = np.where(norm > _THETA13, np.ceil(np.log2(norm / _THETA13)), 0.0).astype(int)
    out = np.empty_like(A)
    eye = np.eye(shape[-1])
    b = _PADE13
    for s in np.unique(sq):
        sel = np.flatnonzero(sq == s)
        X = A[sel] / 2.0 ** s
        X2 = X @ X
        X4 = X2 @ X2
        X6 = X4 @ X2
        U = X @ (X6 @ (b[13] * X6 + b[11] * X4 + b[9] * X2)
                 + b[7] * X6 + b[5] * X4 + b[3] * X2 + b[1] * eye)
        V = X6 @ (b[12] * X6 + b[10] * X4 + b[8] * X2) + b[6] * X6 + b[4] * X4 \
            + b[2] * X2 + b[0] * eye
        R = np.linalg.solve(V - U, V + U)
        for _ in range(int(s)):
            R = R @ R
        out[sel] = R
    return out.reshape(shape)


def state_scales(p: LineProperties, h: float) -> np.ndarray:
    """Diagonal state scales for a piece of length ``h``: displacement 1,
    rotation 1/h, force |EI|/h^3, moment |EI|/h^2, pressure |EI|/(h^3 Af),
    volume Af -- entries of the scaled ``A h`` are then of order ``|lambda| h``."""
    Fs = abs(p.EI) / h ** 3
    return np.array([1.0] * 3 + [1.0 / h] * 3 + [Fs] * 3 + [Fs * h] * 3
                    + [Fs / p.Af, p.Af])


def bend_field_matrices(p: LineProperties, curvature: float, omega: np.ndarray,
                        lengths: np.ndarray) -> np.ndarray:
    """Field matrices ``T(h) = expm(A h)`` of a bend, shape ``(n, m, 14, 14)``.

    The rotating frame makes ``A`` constant, so this is the exact transfer
    over an arc of length ``h`` from the local frame at its start to the
    local frame at its end.  Meant for pieces with ``|lambda| h <= 3``
    (the solver's pieces), where the scaled exponential is well conditioned.

    Parameters
    ----------
    p : LineProperties
        With the flexibility factor applied.
    curvature : float
        ``1/R`` [1/m].
    omega : (n,) array
    lengths : (m,) array
        Arc lengths [m] (0 allowed).
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=complex))
    L = np.atleast_1d(np.asarray(lengths, dtype=float))
    n, m = omega.shape[0], L.shape[0]
    A = bend_system_matrix(p, curvature, omega)
    T = np.zeros((n, m, N_STATE, N_STATE), dtype=complex)
    for j, h in enumerate(L):
        if h == 0.0:
            T[:, j] = np.eye(N_STATE)
            continue
        d = state_scales(p, abs(h))
        As = A * (d[None, None, :] / d[None, :, None]) * h      # D^-1 A D h
        for idx in (IN_PLANE, OUT_OF_PLANE):
            ix = np.array(idx)
            E = expm_batch(As[:, ix[:, None], ix[None, :]])
            T[:, j, ix[:, None], ix[None, :]] = E * (d[ix][None, :, None] / d[ix][None, None, :])
    return T


def bend_max_wavenumber(p: LineProperties, curvature: float, omega_max: float) -> float:
    """A bound on ``|lambda|`` [1/m] of the bend's ``A(omega)`` for ``|omega| <= omega_max``.

    The eigenvalues are taken on 33 real frequencies from 0 to ``omega_max``
    (they grow with the frequency like the straight pipe's, with the
    curvature's ``kappa, 2 kappa`` at low frequency), and for a viscoelastic
    wall also on the arc of :func:`pipefsi.elements.straight.bound_frequencies`,
    times 1.05.
    """
    w = np.linspace(0.0, max(float(omega_max), 1e-12), 33).astype(complex)
    if p.frequency_dependent:   # a viscoelastic wall: also complex frequencies
        w = np.concatenate([w, bound_frequencies(p, max(float(omega_max), 1e-12))[1:]])
    A = bend_system_matrix(p, curvature, w)
    d = state_scales(p, 1.0)
    As = A * (d[None, None, :] / d[None, :, None])
    lam = 0.0
    for idx in (IN_PLANE, OUT_OF_PLANE):
        ix = np.array(idx)
        lam = max(lam, float(np.abs(np.linalg.eigvals(As[:, ix[:, None], ix[None, :]])).max()))
    return 1.05 * lam


def ry_rotation(phi: np.ndarray) -> np.ndarray:
    """Rotation about the local ``ey`` by ``phi`` [rad], shape ``phi.shape + (3, 3)``.

    The frame of a bend at arc length ``s`` is ``R0 @ ry_rotation(s / R)``
    (``ez(s) = cos phi ez0 + sin phi ex0``, ``ex(s) = cos phi ex0 - sin phi ez0``).
    """
    phi = np.asarray(phi, dtype=float)
    c, s = np.cos(phi), np.sin(phi)
    out = np.zeros(phi.shape + (3, 3))
    out[..., 0, 0] = c
    out[..., 0, 2] = s
    out[..., 1, 1] = 1.0
    out[..., 2, 0] = -s
    out[..., 2, 2] = c
    return out


def arc_angle(chord: float, radius: float) -> float:
    """Arc angle [rad] of a chord of length ``chord`` on a circle of ``radius``."""
    return 2.0 * math.asin(min(1.0, chord / (2.0 * radius)))


def flexibility_characteristic(section, radius: float) -> float:
    """``h = T R1 / r2^2`` (ASME B31.3-2006 App. D, Table D300): ``T`` the wall
    thickness, ``R1`` the bend radius, ``r2`` the mean radius of the pipe [m]."""
    T = section.thickness
    r2 = section.inner_radius + 0.5 * T
    return T * radius / r2 ** 2


def flexibility_factor(section, radius: float, pressure: float = 0.0,
                       rule: str = "B31.3") -> float:
    """Flexibility factor of a bend by a piping-code rule.

    ``k = 1.65 / h`` (not below 1) with ``h`` from
    :func:`flexibility_characteristic`, divided by the pressure correction
    ``1 + 6 (P/E) (r2/T)^(7/3) (R1/r2)^(1/3)`` (B31.3-2006 App. D, Table
    D300, Note 5), with ``E`` the modulus under a held load (the relaxed
    modulus of a viscoelastic wall,
    :attr:`pipefsi.materials.Material.static_modulus`).  One factor for
    in-plane and out-of-plane bending; the torsional stiffness is not
    changed.  ASME B31J-2017 is not offered
    (:data:`pipefsi.model.UNAVAILABLE_FLEXIBILITY_RULES`).

    Parameters
    ----------
    section : Section
    radius : float
        Bend radius ``R1`` [m].
    pressure : float
        Mean gauge pressure ``P`` [Pa] (0: no correction).
    rule : {"B31.3"}

    Returns
    -------
    float
        ``k >= 1``.
    """
    if rule != "B31.3":
        raise ValueError(f"unknown flexibility rule {rule!r}; allowed: 'B31.3'")
    h = flexibility_characteristic(section, radius)
    k = 1.65 / h
    T = section.thickness
    r2 = section.inner_radius + 0.5 * T
    E = section.material.static_modulus      # the mean pressure is a held load
    k = k / (1.0 + 6.0 * (pressure / E) * (r2 / T) ** (7.0 / 3.0) * (radius / r2) ** (1.0 / 3.0))
    return max(1.0, k)
