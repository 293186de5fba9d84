"""Exact wave-front solution of the four-equation axial model (test oracle).

Independent of pipefsi: written from docs/theory.md#field-equations (thin-wall
coefficients, Tijsseling's form) and docs/theory.md#references (Delft Problem A)
with numpy only; it shares no code with ``src/``.

Model.  Time-domain form of the axial block of docs/theory.md#field-equations
(``j omega -> d/dt``), in y = (V, P, v, N): liquid velocity, pressure, wall
axial velocity, wall axial force (tension positive)::

    rho_f V_t + P_z = 0                              liquid momentum
    rho_t At v_t - N_z = 0                           wall momentum
    V_z + P_t / Ke - (alpha / Af) N_t = 0            liquid continuity
    v_z + alpha P_t - N_t / (E At) = 0               wall strain

with ``At = 2 pi R e``, ``alpha = nu R / (E e)``, ``1/Ke = 1/K + 2 R/(E e)``.
Written as ``A y_t + B y_z = 0`` and diagonalised, ``M = A^-1 B = S diag(c)
S^-1``, the characteristic variables ``r = S^-1 y`` are simply advected,
``r_t + c r_z = 0``, at the four speeds ``+-c_f`` (liquid-type wave) and
``+-c_s`` (wall-type precursor wave).  This is the method of characteristics
on the *exact* characteristic lattice: no grid, no interpolation.

Problem.  Reservoir at z = 0 (P = 0, wall anchored v = 0); closed valve at
z = L, anchored (v = 0) or free and massless (total force
``N - Af P = 0``); at t = 0 the flow V0 through the valve stops.  As a
perturbation from the steady state: everything is zero for t < 0, and at the
valve the liquid moves with the wall, ``V - v = -V0`` for t > 0 (the flow
that can no longer leave the line enters it).  A step excitation gives a
solution that is piecewise constant in t at every z, with jumps only on the
lattice ``t = i L/c_f + j L/c_s`` (i + j even at the valve, odd at the
reservoir).  At each lattice time the two outgoing characteristic values
at a boundary follow from the two incoming ones (each the outgoing value
of the other end one travel time earlier) and the two boundary
conditions, by a 2x2 solve.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["DELFT_A", "AxialPipe", "WaveFrontSolution"]


@dataclass(frozen=True)
class AxialPipe:
    """A straight liquid-filled pipe, thin-wall 4-equation axial data (SI).

    L [m], R inner radius [m], e wall [m], E [Pa], nu [-], rho_t [kg/m^3],
    K liquid bulk modulus [Pa], rho_f [kg/m^3].
    """

    L: float
    R: float
    e: float
    E: float
    nu: float
    rho_t: float
    K: float
    rho_f: float

    @property
    def Af(self) -> float:
        return math.pi * self.R ** 2

    @property
    def At(self) -> float:
        return 2 * math.pi * self.R * self.e

    @property
    def alpha(self) -> float:
        return self.nu * self.R / (self.E * self.e)

    @property
    def inv_Ke(self) -> float:
        return 1 / self.K + 2 * self.R / (self.E * self.e)

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``A, B`` of ``A y_t + B y_z = 0``, y = (V, P, v, N)."""
        A = np.array([[self.rho_f, 0, 0, 0],
                      [0, 0, self.rho_t * self.At, 0],
                      [0, self.inv_Ke, 0, -self.alpha / self.Af],
                      [0, self.alpha, 0, -1 / (self.E * self.At)]], dtype=float)
        B = np.array([[0, 1, 0, 0],
                      [0, 0, 0, -1],
                      [1, 0, 0, 0],
                      [0, 0, 1, 0]], dtype=float)
        return A, B

    def characteristics(self) -> tuple[np.ndarray, np.ndarray]:
        """Speeds ``(c_f, c_s, -c_f, -c_s)`` [m/s] and the matrix ``S`` of
        eigenvectors (columns) of ``A^-1 B`` in that order."""
        A, B = self.matrices()
        lam, S = np.linalg.eig(np.linalg.solve(A, B))
        lam, S = lam.real, S.real          # real: the system is hyperbolic
        pos = np.flatnonzero(lam > 0)
        neg = np.flatnonzero(lam < 0)
        pos = pos[np.argsort(lam[pos])]    # liquid wave (slower) first
        neg = neg[np.argsort(-lam[neg])]
        order = np.concatenate([pos, neg])
        return lam[order], S[:, order]


#: Delft Hydraulics benchmark Problem A (docs/theory.md#references)
DELFT_A = AxialPipe(L=20.0, R=0.3985, e=0.008, E=210e9, nu=0.3, rho_t=7900.0,
                    K=2.1e9, rho_f=1000.0)


class WaveFrontSolution:
    """Exact response of Problem A to instantaneous valve closure.

    Parameters
    ----------
    pipe : AxialPipe
    valve : {"anchored", "free"}
    V0 : float
        Initial flow velocity [m/s] (stopped at t = 0).
    t_max : float
        Last time of interest [s].
    """

    def __init__(self, pipe: AxialPipe, valve: str, V0: float, t_max: float) -> None:
        if valve not in ("anchored", "free"):
            raise ValueError(valve)
        self.pipe, self.valve, self.V0, self.t_max = pipe, valve, float(V0), float(t_max)
        self.c, self.S = pipe.characteristics()
        self.tau = pipe.L / self.c[:2]                 # travel times (liquid, wall wave)
        # boundary conditions C y = g at each end
        C0 = np.array([[0, 1, 0, 0], [0, 0, 1, 0]], dtype=float)      # P = 0, v = 0
        g0 = np.zeros(2)
        if valve == "anchored":
            CL = np.array([[0, 0, 1, 0], [1, 0, -1, 0]], dtype=float)  # v = 0, V - v = -V0
        else:
            CL = np.array([[0, -pipe.Af, 0, 1], [1, 0, -1, 0]], dtype=float)  # N - Af P = 0
        gL = np.array([0.0, -self.V0])
        # outgoing r at z = 0 are the + families (0, 1); at z = L the - families (2, 3)
        self._bc = {
            0: (np.linalg.inv(C0 @ self.S[:, :2]), C0 @ self.S[:, 2:], g0),
            1: (np.linalg.inv(CL @ self.S[:, 2:]), CL @ self.S[:, :2], gL),
        }
        self._times = {0: [], 1: []}                   # event times per end
        self._vals = {0: [], 1: []}                    # outgoing (2,) after each event
        self._run()

    # ------------------------------------------------------------------
    def _lattice(self, end: int) -> list[float]:
        tf, ts = self.tau
        out = []
        for i in range(int(self.t_max / tf) + 2):
            for j in range(int(self.t_max / ts) + 2):
                t = i * tf + j * ts
                if t <= self.t_max + tf and (i + j) % 2 == (0 if end == 1 else 1):
                    out.append(t)
        return out

    def _outgoing(self, end: int, t: float) -> np.ndarray:
        """Outgoing characteristic values of ``end`` just after time t (0 before any event)."""
        eps = 1e-9 * float(self.tau.min())
        k = bisect.bisect_right(self._times[end], t + eps)
        return self._vals[end][k - 1] if k > 0 else np.zeros(2)

    def _run(self) -> None:
        events = sorted([(t, 1) for t in self._lattice(1)] + [(t, 0) for t in self._lattice(0)])
        for t, end in events:
            other = 1 - end
            r_in = np.array([self._outgoing(other, t - self.tau[0])[0],
                             self._outgoing(other, t - self.tau[1])[1]])
            inv, Cin, g = self._bc[end]
            r_out = inv @ (g - Cin @ r_in)
            self._times[end].append(t)
            self._vals[end].append(r_out)

    # ------------------------------------------------------------------
    def state(self, z: float, t: np.ndarray) -> np.ndarray:
        """y = (V, P, v, N) at position z [m] and times t [s], shape (n, 4).

        At a jump time the value after the jump is returned (right limit).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        L = self.pipe.L
        out = np.zeros((t.size, 4))
        for n, tn in enumerate(t):
            r = np.zeros(4)
            for k in range(2):
                r[k] = self._outgoing(0, tn - z / self.c[k])[k]
                r[2 + k] = self._outgoing(1, tn - (L - z) / self.c[k])[k]
            out[n] = self.S @ r
        return out

    def jump_times(self, z: float) -> np.ndarray:
        """Sorted times in [0, t_max] at which the state at z can jump [s]."""
        L = self.pipe.L
        ts = {0.0}
        for k in range(2):
            ts.update(t0 + z / self.c[k] for t0 in self._times[0])
            ts.update(tl + (L - z) / self.c[k] for tl in self._times[1])
        arr = np.array(sorted(t for t in ts if 0.0 <= t <= self.t_max))
        # lattice points that coincide to rounding are one front
        keep = np.concatenate([[True], np.diff(arr) > 1e-9 * float(self.tau.min())])
        return arr[keep]
