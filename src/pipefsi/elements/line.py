"""Line-element kernels: what the solver core needs from a straight pipe or a bend.

A line element has field equations ``dS/ds = A(omega) S`` with ``A``
constant along its arc length ``s`` in its local frame (fixed for a
straight pipe, turning with the tangent for a bend).  The solver core
(:class:`pipefsi.solve.nodal.NodalSystem`) treats both through this one
interface:

* :meth:`LineKernel.max_wavenumber` -- a bound on ``|lambda|`` (sets the
  pieces, ``|lambda| h <= 3``);
* :meth:`LineKernel.stiffness` -- the exact end stiffness, ``log det T12``
  and the clamped-end counts of segments (:mod:`pipefsi.elements.stiffness`);
* :attr:`LineKernel.nonzeros` -- the positions its end stiffness fills;
* :meth:`LineKernel.field_matrix` -- ``T(h)`` of one piece, for states inside
  a piece (energies, interpolation).

The frame of the element at ``s`` is ``R0 @ ry_rotation(curvature * s)``
(:meth:`pipefsi.model.Model.frame`), so the stiffness of a segment from
``s0`` to ``s1`` relates the end states in the frames at ``s0`` and ``s1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bend import BEND_END_BLOCKS, bend_field_matrices, bend_max_wavenumber, bend_system_matrix
from .flow import (flow_field_matrices, flow_max_wavenumber, flow_stiffness, flow_system_matrix,
                   outlet_stiffness)
from .stiffness import block_nonzeros, block_segment_stiffness, segment_stiffness
from .straight import (END_BLOCKS, LineProperties, bound_frequencies, end_stiffness_nonzeros,
                       field_blocks, field_matrices, max_wavenumber, system_matrix)

__all__ = ["LineKernel", "StraightKernel", "BendKernel", "FlowKernel", "line_kernel"]


class LineKernel:
    """Interface of a line element's field equations (see the module docstring)."""

    props: LineProperties
    curvature: float = 0.0
    #: mean velocity of the liquid along the axis [m/s] (:class:`FlowKernel`)
    mean_velocity: float = 0.0

    @property
    def nonzeros(self) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - interface
        """``(rows, cols)`` of the local end stiffness entries that can be nonzero."""
        raise NotImplementedError

    def max_wavenumber(self, omega_max: float) -> float:  # pragma: no cover - interface
        """Bound on ``|lambda|`` [1/m] for ``|omega| <= omega_max``."""
        raise NotImplementedError

    def field_matrices(self, omega: np.ndarray, lengths: np.ndarray) -> np.ndarray:  # pragma: no cover
        """Local field matrices ``(n, m, 14, 14)`` of pieces of the given lengths."""
        raise NotImplementedError

    def stiffness(self, omega: np.ndarray, lengths: np.ndarray, kmax: float, *,
                  count: bool = False, dense: bool = True,
                  logdet: bool = True):  # pragma: no cover - interface
        """As :func:`pipefsi.elements.stiffness.segment_stiffness`; with
        ``dense=False`` ``K`` holds only the entries at :attr:`nonzeros`.
        With ``logdet=False`` a kernel may return zeros for ``log D`` (the
        forced response does not need it) instead of computing it."""
        raise NotImplementedError

    def field_matrix(self, omega: np.ndarray, h: float) -> np.ndarray:
        """Local field matrix ``(n, 14, 14)`` of one piece of length ``h`` [m]."""
        return self.field_matrices(omega, np.array([h]))[:, 0]

    def system_matrix(self, omega: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        """``A(omega)`` of ``dS/ds = A S`` in the local frame, ``(n, 14, 14)``."""
        raise NotImplementedError


@dataclass(frozen=True, eq=False)
class StraightKernel(LineKernel):
    """A straight pipe or hose: decoupled blocks in closed form."""

    props: LineProperties

    @property
    def nonzeros(self):
        return block_nonzeros(END_BLOCKS)

    def max_wavenumber(self, omega_max: float) -> float:
        return float(np.max(max_wavenumber(self.props, bound_frequencies(self.props, omega_max))))

    def field_matrices(self, omega, lengths):
        return field_matrices(self.props, omega, lengths)

    def system_matrix(self, omega):
        return system_matrix(self.props, np.atleast_1d(np.asarray(omega, dtype=complex)))

    def stiffness(self, omega, lengths, kmax, *, count=False, dense=True, logdet=True):
        if not dense:   # the compiled closed forms (the NumPy ones are their reference)
            return end_stiffness_nonzeros(self.props, omega, lengths, kmax, count=count,
                                          logdet=logdet)
        return block_segment_stiffness(lambda w, h: field_blocks(self.props, w, h), END_BLOCKS,
                                       omega, lengths, kmax, count=count, dense=dense)


@dataclass(frozen=True, eq=False)
class BendKernel(LineKernel):
    """A constant-radius bend (:mod:`pipefsi.elements.bend`): in-plane and
    out-of-plane blocks coupled through the curvature.

    ``props`` carry the flexibility factor already (bending stiffness / k).
    """

    props: LineProperties
    curvature: float

    @property
    def nonzeros(self):
        return block_nonzeros(BEND_END_BLOCKS)

    def max_wavenumber(self, omega_max: float) -> float:
        return bend_max_wavenumber(self.props, self.curvature, omega_max)

    def field_matrices(self, omega, lengths):
        return bend_field_matrices(self.props, self.curvature, omega, lengths)

    def system_matrix(self, omega):
        return bend_system_matrix(self.props, self.curvature,
                                  np.atleast_1d(np.asarray(omega, dtype=complex)))

    def stiffness(self, omega, lengths, kmax, *, count=False, dense=True, logdet=True):
        res = segment_stiffness(self.field_matrices, omega, lengths, kmax, count=count)
        if dense:
            return res
        r, c = self.nonzeros
        return (res[0][:, :, r, c],) + tuple(res[1:])


@dataclass(frozen=True, eq=False)
class FlowKernel(LineKernel):
    """A straight pipe or hose with a mean flow or a static effective tension,
    or a bend with a mean flow (:mod:`pipefsi.elements.flow`).

    The blocks stay decoupled (same nonzeros as :class:`StraightKernel`, or
    :class:`BendKernel` for a bend), but with flow the end stiffness is not
    symmetric; ``count`` is then
    meaningful at ``omega = 0`` only (the static stiffness is symmetric
    there; in a bend to ~1e-5 relative, docs/flow.md#bends).  Without flow (``mean_velocity = 0``, a prestressed line) the
    line is conservative and ``count`` holds at every real frequency of an
    undamped wall.
    """

    props: LineProperties
    mean_velocity: float
    #: static effective tension ``T_wall - p Af`` [N] (:func:`pipefsi.elements.flow.effective_tension`)
    tension: float = 0.0
    #: an outlet at the segment's start (0) or end (1), where the node balance is on the
    #: total force (:func:`pipefsi.elements.flow.outlet_stiffness`); None: no outlet
    outlet: int | None = None
    #: ``1/R`` [1/m] of a bend (0: straight); a bend carries no given ``tension``
    curvature: float = 0.0

    @property
    def nonzeros(self):
        return block_nonzeros(BEND_END_BLOCKS if self.curvature else END_BLOCKS)

    def max_wavenumber(self, omega_max: float) -> float:
        return flow_max_wavenumber(self.props, self.mean_velocity, omega_max,
                                   tension=self.tension, curvature=self.curvature)

    def field_matrices(self, omega, lengths):
        return flow_field_matrices(self.props, self.mean_velocity, omega, lengths,
                                   tension=self.tension, curvature=self.curvature)

    def system_matrix(self, omega):
        return flow_system_matrix(self.props, self.mean_velocity, omega,
                                  tension=self.tension, curvature=self.curvature)

    def stiffness(self, omega, lengths, kmax, *, count=False, dense=True, logdet=True):
        res = flow_stiffness(self.props, self.mean_velocity, omega, lengths, kmax, count=count,
                             tension=self.tension, curvature=self.curvature)
        if self.outlet is not None:
            res = (outlet_stiffness(self.props, self.mean_velocity, omega, res[0],
                                    self.outlet, tension=self.tension,
                                    curvature=self.curvature),) + tuple(res[1:])
        if dense:
            return res
        r, c = self.nonzeros
        return (res[0][:, :, r, c],) + tuple(res[1:])


def line_kernel(props: LineProperties, curvature: float = 0.0,
                mean_velocity: float = 0.0, tension: float = 0.0) -> LineKernel:
    """The kernel of a line with coefficients ``props``, curvature ``1/R`` [1/m],
    mean liquid velocity [m/s] and static effective tension [N] (not in a bend,
    whose steady wall force follows from the flow: docs/flow.md#bends)."""
    if curvature != 0.0 and tension != 0.0:
        raise ValueError("a static effective tension in a bend is not supported (its steady "
                         "wall force is p Af + rho_f Af V^2: docs/flow.md#bends)")
    if mean_velocity != 0.0 or tension != 0.0:
        return FlowKernel(props, float(mean_velocity), float(tension),
                          curvature=float(curvature))
    if curvature == 0.0:
        return StraightKernel(props)
    return BendKernel(props, float(curvature))
