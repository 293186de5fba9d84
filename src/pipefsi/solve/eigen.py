"""Complete natural frequencies of the node system: counted, then computed.

Three paths (docs/solver.md sec. 4): undamped models by Wittrick-Williams
counts and Newton (:func:`undamped_eigenvalues`); damped models by
continuation from the conservative model, certified by the argument
principle on the searched region's boundary (:func:`damped_by_continuation`);
and, where that cannot be certified, the cell algorithm described below
(:func:`eigenvalues_in_band`).

The function whose zeros are the natural frequencies is the entire
``det G(omega)`` of the station-level system; it equals
``det K(omega) * prod_e D_e(omega)`` up to a constant, ``K`` the node-level
dynamic stiffness and ``D_e`` the clamped-end determinant of each line
segment (:mod:`pipefsi.solve.nodal`), and that product is what is
evaluated: one block elimination of the small ``K`` per point, vectorised
over all points of an edge or circle.  ``K^-1`` (with a node inside every
element, so that no mode is hidden at rest on all nodes) gives Beyn's
moments.  Below, ``G`` stands for that pair.

Pipeline:

1. The band ``[omega_lo, omega_hi]`` is cut into rectangular cells in the
   complex ``omega`` plane, graded towards 0 so that rigid-body eigenvalues
   at ``omega = 0`` stay far from every contour.
2. Per cell, the **argument principle** counts the eigenvalues inside: the
   phase of ``det G`` (the block pivots' determinants and the segments'
   ``log D``) is followed along the boundary,
   sampled at the Gauss-Legendre nodes of each edge and bisected wherever a
   step exceeds ``pi/2``.  ``G`` is entire in ``omega``, so the winding
   number is the number of eigenvalues inside, multiplicity included.
   Cells holding too many are split.
3. Per non-empty cell, **Beyn's contour-integral method** -- from the very
   factorisations used for the count -- gives approximations of exactly that
   many eigenvalues.  If the rank of Beyn's moment matrix disagrees with the
   count, the count is repeated with the stricter rule that both halves of
   every sampled interval turn by less than ``pi/2`` (aliasing guard).
4. Close approximations are **refined** on small disjoint circles
   (trapezoid rule, geometric convergence); each circle's own count
   confirms the multiplicity.  One step of shifted inverse iteration
   cleans the eigenvectors, and every pair is checked by its relative
   residual ``|G x| / (|G|_1 |x|)``.
5. Every cell must then hold exactly as many refined eigenvalues as it
   counted.  Pass-1 approximations can be poor -- in a crowded cell an
   eigenvalue a few percent of the width from an edge spoils the quadrature
   of all of them -- and a poor one either finds no confirming circle or
   leads its circle to an eigenvalue of another cell.  Either way the
   cells concerned are cut in halves at a spectral gap and solved again
   (circles already confirmed are reused), at most ``_MAX_ROUNDS`` times.

For undamped models ``G(conj z) = conj G(z)``: eigenvalues are real and
only the upper half of every contour is evaluated (the lower half follows
by conjugation), halving the work.

An eigenvalue closer to a cell edge than the sampling can resolve moves the
edge; a failure to verify raises :class:`~pipefsi.errors.SolverError`
rather than returning an incomplete list.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import SolverError
from .nodal import NodalSystem

__all__ = ["EigenResult", "eigenvalues_in_band"]

log = logging.getLogger(__name__)

_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)  # Beyn and phase nodes per cell edge
_GL_T = 0.5 * (_GL_X + 1.0)           # on [0, 1]
_MAX_CELL_COUNT = 12                  # split cells holding more eigenvalues
_N_PROBE = _MAX_CELL_COUNT + 4        # columns of Beyn's probing matrix
_PHASE_STEP = math.pi / 2             # largest accepted phase step between samples
_MAX_DEPTH = 14                       # bisections of one interval before the edge moves
_EDGE_MARGIN = 0.08                   # eigenvalues closer to a vertical edge (x width) move it
_EDGE_CLEARANCE = 0.15                # outward moves of the band ends (x width)
_RANK_GAP = 1e-2                      # singular-value ratio that calls for a strict recount
_CLUSTER_TOL = 1e-3                   # approximations this close (x cell width) refine together
_MAX_ROUNDS = 8                       # re-layouts of cells whose refinement failed
_REFINE_ABOVE = 1e-15                 # residual above which a damped eigenpair is refined
_RESIDUAL_OK = 1e-10                  # largest residual the fast paths may return


def _wrap(x: float) -> float:
    return (x + math.pi) % (2 * math.pi) - math.pi


class _NearEigenvalue(Exception):
    def __init__(self, z: complex) -> None:
        super().__init__(z)
        self.z = z


class _NearLevel(_NearEigenvalue):
    """An eigenvalue near a horizontal edge between stacked cells."""


class _IsolationFailure(SolverError):
    """No counted circle confirms a group of pass-1 approximations.

    ``members`` are their indices: pass 1 left them too inaccurate (or
    spurious), so the cells they came from are laid out again, finer.
    """

    def __init__(self, z: complex, members: list[int]) -> None:
        super().__init__(f"could not isolate the eigenvalue(s) near {z.real / (2 * math.pi):.6g} Hz")
        self.z = z
        self.members = members


@dataclass
class _EdgeData:
    winding: float        # phase change along the edge
    S0: np.ndarray        # int G^-1 V dz      (Gauss-Legendre)
    S1: np.ndarray        # int z G^-1 V dz


class _Sampler:
    """Factorisations of G at points of the complex plane, with caches."""

    def __init__(self, system: NodalSystem, real: bool, rng: np.random.Generator) -> None:
        self.system = system
        self.real = real
        n = system.size
        ell = min(n, _N_PROBE)
        V = rng.standard_normal((n, ell))
        self.V = V if real else V + 1j * rng.standard_normal((n, ell))
        self.n_lu = 0
        self._phase: dict[complex, float] = {}
        self._edges: dict[tuple, _EdgeData] = {}
        self.memo: dict[tuple, object] = {}   #: refinement results, reused when a round is repeated

    def evaluate(self, zs, solve: bool = True):
        """``log det`` (entire, up to a constant) and ``K^-1 V`` at many points.

        Returns ``(logdet (n,), X (n, size, ell) or None)``; the phase of every
        point is cached.  A non-finite log-determinant (an exactly singular
        pivot: the point is an eigenvalue) raises ``_NearEigenvalue``.
        """
        zs = np.atleast_1d(np.asarray(zs, dtype=complex))
        if zs.size == 0:
            return np.zeros(0, complex), None
        from .kernel import solve_chunk
        system = self.system
        vals, ld_seg = system.source_values(zs, logdet=True)
        ell = self.V.shape[1] if solve else 0
        B = np.broadcast_to(self.V[None, :, :ell], (zs.shape[0], system.size, ell))
        # the block LU with pivoting inside the blocks: the contour points'
        # log-determinants and solves need no pivot test (see frf.iter_states)
        X, res, ld = solve_chunk(system.elimination_plan, vals, B, logdet=True, pivoting=True)
        logdet = ld + ld_seg
        self.n_lu += zs.shape[0]
        bad = ~np.isfinite(logdet)
        if np.any(bad):
            raise _NearEigenvalue(complex(zs[np.argmax(bad)]))
        for z, ld in zip(zs, logdet):
            self._phase[complex(z)] = float(ld.imag)
        if not solve:
            return logdet, None
        # a pivot block next to a sub-network's resonance spoils the block
        # elimination: those points are solved again with pivoting
        for i in np.flatnonzero(~(res <= 1e-11)):
            Xi = self.solve_at(complex(zs[i]), self.V)
            if Xi is None:
                raise _NearEigenvalue(complex(zs[i]))
            X[i] = Xi
        return logdet, X

    def solve_at(self, z: complex, B: np.ndarray) -> np.ndarray | None:
        """``K(z)^-1 B`` at one point by a sparse LU with partial pivoting (at an
        eigenvalue a block pivot may be singular too); None where exactly singular."""
        import scipy.sparse.linalg as spl
        self.n_lu += 1
        try:
            X = spl.splu(self.system.matrix(complex(z))).solve(np.asarray(B, dtype=complex))
        except RuntimeError:
            return None
        return X if np.all(np.isfinite(X)) else None

    def phases(self, zs) -> list[float]:
        zs = [complex(z) for z in zs]
        todo = list(dict.fromkeys(z for z in zs if z not in self._phase))
        self.evaluate(todo, solve=False)
        return [self._phase[z] for z in zs]

    def edges(self, segs: list[tuple[complex, complex]], strict: bool = False) -> list[_EdgeData]:
        """Phase change and Beyn moments along each segment ``z0 -> z1`` (cached).

        The Gauss-Legendre nodes of every new segment are evaluated in one
        batch, and the bisection of intervals whose phase step is too large
        proceeds level by level over all segments together (the points
        sampled, and so the results, are those of one segment at a time).
        """
        out: list[_EdgeData | None] = [None] * len(segs)
        todo = []
        for i, (z0, z1) in enumerate(segs):
            if (z0, z1, strict) in self._edges:
                out[i] = self._edges[(z0, z1, strict)]
            elif (z1, z0, strict) in self._edges:
                e = self._edges[(z1, z0, strict)]
                out[i] = _EdgeData(-e.winding, -e.S0, -e.S1)
            elif not any(t[1:] == (z0, z1) for t in todo):
                todo.append((i, z0, z1))
        if todo:
            new_gl = [(z0, z1) for _, z0, z1 in todo if (z0, z1, False) not in self._edges]
            moments = {}
            if new_gl:
                nodes = np.concatenate([z0 + _GL_T * (z1 - z0) for z0, z1 in new_gl])
                ends = [z for seg in new_gl for z in seg if z not in self._phase]
                _, X = self.evaluate(np.concatenate([nodes, np.array(list(dict.fromkeys(ends)),
                                                                     dtype=complex)]))
                ng = _GL_T.size
                for k, (z0, z1) in enumerate(new_gl):
                    dz = z1 - z0
                    Xk = X[k * ng:(k + 1) * ng]
                    wq = 0.5 * _GL_W * dz
                    moments[(z0, z1)] = (np.einsum("n,nij->ij", wq, Xk),
                                         np.einsum("n,nij->ij", wq * nodes[k * ng:(k + 1) * ng], Xk))
            for _, z0, z1 in todo:
                if (z0, z1) not in moments:
                    base = self._edges[(z0, z1, False)]
                    moments[(z0, z1)] = (base.S0, base.S1)
            windings = self._windings([(z0, z1) for _, z0, z1 in todo], strict)
            for (_, z0, z1), w in zip(todo, windings):
                S0, S1 = moments[(z0, z1)]
                self._edges[(z0, z1, strict)] = _EdgeData(w, S0, S1)
            for i, (z0, z1) in enumerate(segs):
                if out[i] is None:
                    out[i] = self._edges[(z0, z1, strict)]
        return out

    def _windings(self, segs: list[tuple[complex, complex]], strict: bool) -> list[float]:
        """Phase change along each segment, bisecting all segments level by level."""
        ts = [0.0] + list(_GL_T) + [1.0]
        pts = [z0 + t * (z1 - z0) for z0, z1 in segs for t in ts]
        ph = self.phases(pts)
        n_t = len(ts)
        total = [0.0] * len(segs)
        level = [(k, ts[i], ph[k * n_t + i], ts[i + 1], ph[k * n_t + i + 1])
                 for k in range(len(segs)) for i in range(n_t - 1)]
        depth = 0
        while level:
            if not strict:
                keep = []
                for k, ta, pa, tb, pb in level:
                    d = _wrap(pb - pa)
                    if abs(d) < _PHASE_STEP:
                        total[k] += d
                    else:
                        keep.append((k, ta, pa, tb, pb))
                level = keep
                if not level:
                    break
            if depth >= _MAX_DEPTH:
                k, ta, _, tb, _ = level[0]
                z0, z1 = segs[k]
                raise _NearEigenvalue(z0 + 0.5 * (ta + tb) * (z1 - z0))
            mids = [0.5 * (ta + tb) for _, ta, _, tb, _ in level]
            pms = self.phases([segs[k][0] + tm * (segs[k][1] - segs[k][0])
                               for (k, *_), tm in zip(level, mids)])   # one batch per level
            nxt = []
            for (k, ta, pa, tb, pb), tm, pm in zip(level, mids, pms):
                d1, d2 = _wrap(pm - pa), _wrap(pb - pm)
                if strict and abs(d1) < _PHASE_STEP and abs(d2) < _PHASE_STEP:
                    total[k] += d1 + d2
                    continue
                nxt += [(k, ta, pa, tm, pm), (k, tm, pm, tb, pb)]
            level = nxt
            depth += 1
        return total


@dataclass
class _Cell:
    x0: float
    x1: float
    y0: float
    y1: float
    strict: bool = False
    shift: float = 0.0   #: offset of the inner levels of a stack (fraction of a level)
    tries: int = 0       #: level shifts tried against unexplained pollution

    def stack(self, damped: bool) -> list["_Cell"]:
        """Cells stacked in Im omega, each about as tall as 1.5 widths.

        Beyn's quadrature on a tall, thin rectangle is poor; damped models
        searched to a large damping ratio need tall columns, so a column is
        cut into squat cells (their counts add up to the column's).
        """
        h = self.y1 - self.y0
        w = self.x1 - self.x0
        nv = max(1, int(math.ceil(h / (1.5 * w)))) if damped else 1
        if nv % 2 == 0 and self.y0 == -self.y1:
            # a column of a growing search is symmetric about the real axis, where an
            # undamped model with flow has its eigenvalues: with an even count the
            # middle level would lie on it (and a shifted one next to it); an odd
            # count keeps the axis inside the middle cell (|shift| <= 0.4 < 1/2)
            nv += 1
        if nv == 1:
            return [self]
        levels = [self.y0] + [self.y0 + (i + self.shift) * h / nv for i in range(1, nv)] + [self.y1]
        return [_Cell(self.x0, self.x1, a, b, self.strict) for a, b in zip(levels[:-1], levels[1:])]

    def path(self, real: bool) -> list[complex]:
        """Corners of the contour: full rectangle, or its upper half (real case)."""
        if real:
            return [complex(self.x1, 0.0), complex(self.x1, self.y1),
                    complex(self.x0, self.y1), complex(self.x0, 0.0)]
        return [complex(self.x0, self.y0), complex(self.x1, self.y0),
                complex(self.x1, self.y1), complex(self.x0, self.y1), complex(self.x0, self.y0)]

    def contains(self, z: complex) -> bool:
        return self.x0 <= z.real < self.x1 and self.y0 <= z.imag < self.y1


def _prefetch(s: _Sampler, cells: list[_Cell], damped: bool) -> None:
    """Evaluate the edges of all these cells' stacks in a few large batches (the
    cell loop then finds them cached); an eigenvalue next to an edge is left
    for the cell loop to handle."""
    segs = []
    for cell in cells:
        for sub in cell.stack(damped):
            pts = sub.path(s.real)
            segs += list(zip(pts[:-1], pts[1:]))
    try:
        s.edges(list(dict.fromkeys(segs)))
    except _NearEigenvalue:
        pass


def _cell_moments(s: _Sampler, cell: _Cell) -> tuple[int, np.ndarray, np.ndarray]:
    """Eigenvalue count and raw Beyn moments int z^p G^-1 V dz / (2 pi j), p = 0, 1."""
    pts = cell.path(s.real)
    wind = 0.0
    S0 = np.zeros(s.V.shape, dtype=complex)
    S1 = np.zeros(s.V.shape, dtype=complex)
    for e in s.edges(list(zip(pts[:-1], pts[1:])), cell.strict):
        wind += e.winding
        S0 += e.S0
        S1 += e.S1
    if s.real:
        # lower half by conjugation: the closed integral is 2j Im of the upper one
        k = wind / math.pi
        A0, A1 = S0.imag / math.pi, S1.imag / math.pi
    else:
        k = wind / (2 * math.pi)
        A0, A1 = S0 / (2j * math.pi), S1 / (2j * math.pi)
    kr = int(round(k))
    if abs(k - kr) > 1e-6:
        raise SolverError(f"argument principle gave a non-integer count {k}")
    return kr, A0, A1


def _beyn_from_moments(A0: np.ndarray, A1: np.ndarray, k: int, center: complex, radius: float):
    """Beyn's eigenvalue extraction from moments with ``A1`` about ``center``/``radius``.

    Returns eigenvalues, unit eigenvectors and the singular values of ``A0``.
    """
    U, s, Wh = np.linalg.svd(A0, full_matrices=False)
    if s[0] == 0 or s[k - 1] < 1e-14 * s[0]:
        raise SolverError(f"Beyn: rank {k} expected but singular values are {s[:k + 1]}")
    B = U[:, :k].conj().T @ A1 @ Wh[:k].conj().T / s[:k]
    mu, S = np.linalg.eig(B)
    X = U[:, :k] @ S
    return center + radius * mu, X / np.linalg.norm(X, axis=0), s


def _circle(s: _Sampler, c: complex, r: float, k: int):
    """Count and Beyn on a circle with trapezoid nodes (upper half if real).

    Returns ``(count, lam, X)``; ``lam, X`` are None unless the count is ``k``.
    The nodes (``>= 8`` per enclosed eigenvalue, at least 16) keep phase steps
    below ``pi/2`` when every other eigenvalue lies 10 or more radii away; a
    larger step is reported as count -1 (the circle is not clean).  Results
    are cached per ``(c, r, k)`` in ``s.memo`` (a repeated round reuses them).
    """
    key = ("circle", complex(c), float(r), int(k))
    if key not in s.memo:
        s.memo[key] = _circle_eval(s, c, r, k)
    return s.memo[key]


def _circle_eval(s: _Sampler, c: complex, r: float, k: int):
    """:func:`_circle` without the cache (same arguments and result)."""
    if k > s.V.shape[1] - 2:
        return -1, None, None   # more eigenvalues than probing columns can resolve
    n = max(16, 8 * k)
    n += n % 2
    th = 2 * math.pi * (np.arange(n) + 0.5) / n
    if s.real:
        c = complex(c.real, 0.0)
        th = th[: n // 2]
    z = c + r * np.exp(1j * th)
    w = r * np.exp(1j * th) / n           # (1/2 pi j) dz
    try:
        ld, X = s.evaluate(z)
    except _NearEigenvalue:
        return -1, None, None
    ph = [float(p) for p in ld.imag]
    A0 = np.einsum("n,nij->ij", w, X)
    A1 = np.einsum("n,nij->ij", w * (z - c) / r, X)
    if s.real:
        ph = ph + [-p for p in reversed(ph)]
        A0, A1 = 2 * A0.real, 2 * A1.real
    steps = [_wrap(b - a) for a, b in zip(ph, ph[1:] + ph[:1])]
    if max(abs(d) for d in steps) >= math.pi / 2:
        return -1, None, None
    count = int(round(sum(steps) / (2 * math.pi)))
    if count != k or count == 0:
        return count, None, None
    try:
        lam, X, _ = _beyn_from_moments(A0, A1, k, c, r)
    except SolverError:
        return -1, None, None
    return count, lam, X


def _cluster(lam: np.ndarray, tol: float) -> list[list[int]]:
    order = np.argsort(lam.real)
    groups: list[list[int]] = []
    for i in order:
        for g in groups:
            if any(abs(lam[i] - lam[j]) <= tol for j in g):
                g.append(int(i))
                break
        else:
            groups.append([int(i)])
    return groups


def _refine(s: _Sampler, approx: np.ndarray, vecs: list[np.ndarray], width: float,
            floor: float):
    """Refine pass-1 approximations on disjoint circles, each confirmed by its count.

    Close approximations start as one cluster, on a circle of a tenth of the
    distance to the nearest other approximation.  A circle whose count
    disagrees grows (absorbing neighbours) until it agrees.  The result is
    then re-centred (and the circle shrunk back) until it sits in the inner
    5 % of a circle ten times smaller than its distance to the rest: the
    trapezoid error falls like ``(|lam - c| / r)^n`` and ``(r / d)^n``.
    An isolated approximation whose polished eigenvector already has a
    residual below ``1e-12`` (a backward-stable eigenpair) is taken as it is.
    Yields per circle the eigenvalues and eigenvectors.
    """
    n = approx.shape[0]
    unclaimed = set(range(n))
    circles: list[tuple[complex, float]] = []

    def d_ext(c: complex, inside: set[int]) -> float:
        d = [abs(approx[j] - c) for j in range(n) if j not in inside]
        return min(d) if d else 0.1 * width

    def centre(z: complex) -> complex:
        return complex(z.real, 0.0) if s.real else complex(z)

    for g in (_cluster(approx, _CLUSTER_TOL * width) if n else []):
        members = [i for i in g if i in unclaimed]
        if not members:
            continue
        if len(members) == 1:
            i = members[0]
            lam1 = approx[i:i + 1].real.astype(complex) if s.real else approx[i:i + 1]
            key = ("single", complex(lam1[0]))
            if key not in s.memo:
                x1 = _polish_vectors(s, lam1, vecs[i][:, None])
                s.memo[key] = (x1, _residual(s, complex(lam1[0]), x1[:, 0]))
            x1, res1 = s.memo[key]
            if res1 < 1e-12:
                unclaimed.discard(i)
                circles.append((complex(lam1[0]), 0.0))
                yield lam1, x1
                continue
        c = centre(np.mean(approx[members]))
        spread = max(abs(approx[i] - c) for i in members)
        r = max(min(0.1 * d_ext(c, set(members)), 1e-3 * max(abs(c), floor)),
                4 * spread, 1e-12 * width)
        found = None
        for _ in range(12):
            limit = min((abs(c - c2) - r2 for c2, r2 in circles), default=np.inf)
            if r >= limit:
                r = 0.9 * limit
            inside = {j for j in unclaimed if abs(approx[j] - c) < r}
            if set(members) <= inside:
                _, lam, X = _circle(s, c, r, len(inside))
                if lam is not None:
                    found = (c, r, inside, lam, X)
                    break
            r *= 2.0
            if r >= limit:
                break
        if found is None:
            raise _IsolationFailure(c, members)
        c, r, inside, lam, X = found
        for _ in range(4):
            c_new = centre(np.mean(lam))
            spread = float(np.max(np.abs(lam - c_new)))
            r_new = max(min(r, 0.1 * d_ext(c_new, inside)), 4 * spread, 1e-12 * width)
            if np.max(np.abs(lam - c)) <= 0.05 * r and r <= 0.2 * d_ext(c, inside):
                break
            limit = min((abs(c_new - c2) - r2 for c2, r2 in circles), default=np.inf)
            if r_new >= limit:
                break
            _, lam_new, X_new = _circle(s, c_new, r_new, len(inside))
            if lam_new is None:
                break
            c, r, lam, X = c_new, r_new, lam_new, X_new
        circles.append((c, r))
        unclaimed -= inside
        yield lam, X


def _polish_vectors(s: _Sampler, lam: np.ndarray, X: np.ndarray) -> np.ndarray:
    """One step of inverse iteration per eigenvalue, at the eigenvalue itself.

    ``G(lambda)^-1`` -- factorised at the computed eigenvalue, whose tiny
    pivot is harmless (the classical property of inverse iteration) --
    amplifies the null space of ``G(lambda)`` by the inverse of that pivot,
    washing out what quadrature errors put outside it.  A shift would be
    worse: it converges to the null space of ``G(mu)``, off by
    ``|mu - lambda| |G'| / sigma_2``.  Equal eigenvalues (to 1e-12) share one
    factorisation and get an orthonormal basis of their eigenspace.
    """
    out = np.empty(X.shape, dtype=complex)
    done = np.zeros(lam.shape[0], dtype=bool)
    for i in range(lam.shape[0]):
        if done[i]:
            continue
        tol = 1e-12 * max(abs(lam[i]), 1e-300)
        same = np.flatnonzero(~done & (np.abs(lam - lam[i]) <= tol))
        done[same] = True
        X0 = np.linalg.qr(X[:, same])[0]
        if same.size > 1 and max(_residual(s, lam[i], x) for x in X0.T) < 1e-12:
            # a repeated eigenvalue: its pivots differ in size, so G^-1 would tilt
            # the basis towards one null vector; the circle's basis is kept when good
            out[:, same] = X0
            continue
        Y = s.solve_at(lam[i], X0)
        if Y is None:  # exactly singular in floating point: step off by a rounding unit
            Y = s.solve_at(lam[i] + 4e-16 * max(abs(lam[i]), 1e-300), X0)
        Y = X0 if Y is None else Y
        Y = np.linalg.qr(Y)[0] if np.all(np.isfinite(Y)) else X0
        r0 = max(_residual(s, lam[i], x) for x in X0.T)
        r1 = max(_residual(s, lam[i], x) for x in Y.T)
        out[:, same] = Y if r1 <= r0 else X0
    return out


def _residual(s: _Sampler, z: complex, x: np.ndarray) -> float:
    return _matrix_residual(s.system, z, x)


@dataclass
class EigenResult:
    """Eigenvalues (complex angular frequencies) and scaled eigenvectors of G.

    ``omega`` has shape ``(k,)``, ``vectors`` ``(size, k)`` (scaled unknowns;
    convert with :meth:`NodalSystem.station_states`), ``residual`` ``(k,)``,
    ``cluster`` ``(k,)`` the index of the eigenspace each belongs to;
    ``counts`` lists each cell ``(x0, x1, count)``.
    """

    omega: np.ndarray
    vectors: np.ndarray
    residual: np.ndarray
    cluster: np.ndarray
    counts: list[tuple[float, float, int]] = field(default_factory=list)
    n_factorisations: int = 0


def _best_cut(x_edge: float, lo: float, hi: float, known: list[complex]) -> float:
    """Where to put an edge near ``x_edge`` within ``[lo, hi]``: the middle of
    the gap between known eigenvalues (real parts) that is widest for its
    distance from ``x_edge``."""
    xs = sorted({lo, hi} | {z.real for z in known if lo < z.real < hi})
    best, score = 0.5 * (lo + hi), -np.inf
    for a, b in zip(xs[:-1], xs[1:]):
        m = 0.5 * (a + b)
        s = (b - a) - 0.5 * abs(m - x_edge)
        if s > score:
            best, score = m, s
    return best


def _move_edge(pending: list[_Cell], done: list, z: complex, make_cell, floor: float,
               known: list[complex]) -> None:
    """Move the vertical edge of ``pending[0]`` nearest to ``z`` into a gap of
    the spectrum: eigenvalues near an edge spoil both the phase sampling and
    the Beyn quadrature of the two cells sharing it.

    An inner edge moves together with its neighbour's (a done neighbour is
    recomputed) to the middle of the best gap between known eigenvalues.
    The band's own ends move outward (the final filter on the band removes
    what lies outside), except the rigid-body floor, which moves inward.
    """
    cell = pending[0]
    w = cell.x1 - cell.x0
    x = z.real
    known = list(known) + [z]
    if abs(x - cell.x0) <= abs(x - cell.x1):
        prev = [i for i, (c, *_) in enumerate(done) if abs(c.x1 - cell.x0) <= 1e-12 * w]
        if prev:
            pc = done.pop(prev[0])[0]
            lo, hi = pc.x0 + 0.25 * (pc.x1 - pc.x0), cell.x1 - 0.25 * w
            new = _best_cut(cell.x0, lo, hi, known)
            if abs(new - cell.x0) < 1e-3 * w:
                pending[0] = make_cell(pc.x0, cell.x1)   # merge (it splits again if crowded)
                return
            pending[0] = make_cell(new, cell.x1)
            pending.insert(0, make_cell(pc.x0, new))
        else:
            new = min(x, cell.x0) - _EDGE_CLEARANCE * w
            if new < max(0.5 * cell.x0, floor):   # the rigid-body floor: move inward
                new = _best_cut(cell.x0, cell.x0, cell.x0 + 0.5 * w, known)
            pending[0] = make_cell(new, cell.x1)
    else:
        following = len(pending) > 1 and abs(pending[1].x0 - cell.x1) <= 1e-12 * w
        nxt_done = [i for i, (c, *_) in enumerate(done) if abs(c.x0 - cell.x1) <= 1e-12 * w]
        if nxt_done and not following:
            # a cell being solved again has its right neighbour done already: that
            # edge is shared, not the band's end, so the neighbour is redone with it
            pending.insert(1, done.pop(nxt_done[0])[0])
            following = True
        if following:
            nxt = pending[1]
            lo, hi = cell.x0 + 0.25 * w, nxt.x1 - 0.25 * (nxt.x1 - nxt.x0)
            new = _best_cut(cell.x1, lo, hi, known)
            if nxt.x1 - nxt.x0 < 0.5 * w or abs(new - cell.x1) < 1e-3 * w:
                # no room to move into: merge with the neighbour (it splits again if crowded)
                pending[0] = make_cell(cell.x0, nxt.x1)
                del pending[1]
                return
            pending[0] = make_cell(cell.x0, new)
            pending[1] = make_cell(new, nxt.x1)
        else:
            pending[0] = make_cell(cell.x0, max(x, cell.x1) + _EDGE_CLEARANCE * w)


def _ww_counts(system: NodalSystem, omegas: np.ndarray) -> np.ndarray:
    """Wittrick-Williams counts at real frequencies (up to a common constant),
    factorised in chunks that keep the factors within the memory budget."""
    from .frf import factorisation_chunk_size
    w = np.asarray(omegas, dtype=float) + 0j
    step = factorisation_chunk_size(system)
    parts = [system.factorise(w[a:a + step], inertia=True).count for a in range(0, w.size, step)]
    return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)


def undamped_eigenvalues(system: NodalSystem, omega_lo: float, omega_hi: float, *,
                         seed: int = 0, rtol: float = 1e-4, refine: bool = True,
                         fallback: bool = True) -> EigenResult | None:
    """All natural frequencies of an undamped model in ``[omega_lo, omega_hi)``.

    The Wittrick-Williams algorithm: the number of natural frequencies below
    a real ``omega`` is the number of negative eigenvalues of the node
    system's ``K(omega)`` (real symmetric, decreasing in ``omega`` between
    its poles, counted on the block pivots by Sylvester's law) plus the
    clamped-end resonances of its segments below ``omega`` (counted while
    the segment stiffnesses are built, :func:`pipefsi.elements.stiffness.segment_stiffness`).
    Bisection of every interval that holds eigenvalues, all intervals at
    once, brackets each distinct frequency to ``rtol`` relative with its
    multiplicity; the eigenvectors span the null space of ``K`` there
    (inverse iteration with a sparse LU with pivoting), and Newton steps
    on the projected pencil (:func:`_newton_clusters`) converge each
    bracket's eigenvalues quadratically.  A Newton result must stay in its
    certified bracket; where one does not, the brackets are bisected on to
    ``1e-13`` instead.

    Parameters
    ----------
    system : NodalSystem
        Built with ``interior=True`` (so that no mode is at rest on all nodes).
    omega_lo, omega_hi : float
        Band [rad/s]; frequencies below ``1e-4 omega_hi`` (rigid-body modes)
        are not searched.
    seed : int
        Seed of the random start of inverse iteration.
    rtol : float
        Relative width of the brackets handed to Newton.
    refine : bool
        Converge the eigenvalues (else: bracket midpoints and approximate
        eigenvectors, as starting values for :func:`damped_by_continuation`).
    fallback : bool
        Where Newton cannot be certified, bisect to rounding (else return
        None: on a system without interior nodes that is how a mode at rest
        on every node shows).
    """
    if not (0 <= omega_lo < omega_hi):
        raise SolverError(f"invalid band [{omega_lo}, {omega_hi}]")
    floor = 1e-4 * omega_hi
    lo = max(omega_lo, floor)
    grid = np.linspace(lo, omega_hi, 17)
    c = _ww_counts(system, grid).astype(np.int64)
    n_eval = grid.size
    if np.any(np.diff(c) < 0):
        raise SolverError("Wittrick-Williams counts decrease with frequency: the model's "
                          "stiffness is not that of a conservative system")
    counts = [(float(a), float(b), int(cb - ca)) for a, b, ca, cb
              in zip(grid[:-1], grid[1:], c[:-1], c[1:])]
    iv = [(grid[i], grid[i + 1], c[i], c[i + 1]) for i in range(grid.size - 1) if c[i + 1] > c[i]]
    done, n_b = _ww_bisect(system, iv, rtol)
    n_eval += n_b
    clusters = _ww_clusters(done)
    rng = np.random.default_rng(seed)
    start = [(np.full(k, 0.5 * (a + b), dtype=complex), X) for (a, b, k), X in
             zip(clusters, _null_spaces(system, clusters, rng))]
    refined = start
    if refine and start:
        refined = _newton_clusters(system, start, real=True)
        ok = refined is not None and all(
            np.all((lam.real >= a - 1e-9 * b) & (lam.real <= b * (1 + 1e-9)))
            for (lam, _), (a, b, _) in zip(refined, clusters))
        if ok:
            r = _residuals(system, np.concatenate([lam.real for lam, _ in refined]) + 0j,
                           np.concatenate([X for _, X in refined], axis=1))
            ok = bool(np.all(r <= _RESIDUAL_OK))
        n_eval += 40 * len(start)
        if not ok and not fallback:
            log.debug("Wittrick-Williams: Newton not certified")
            return None
        if not ok:   # bisect to rounding instead (from the counts at the cluster ends)
            ends = np.array([x for a, b, _ in clusters for x in (a, b)])
            ce = _ww_counts(system, ends).astype(np.int64)
            n_eval += ends.size
            done, n_b = _ww_bisect(system, [(a, b, int(ce[2 * i]), int(ce[2 * i + 1]))
                                            for i, (a, b, _) in enumerate(clusters)], 1e-13)
            n_eval += n_b
            clusters = _ww_clusters(done)
            refined = []
            for (a, b, k), X in zip(clusters, _null_spaces(system, clusters, rng)):
                refined.append(_rayleigh(system, 0.5 * (a + b), X))
    out_l, out_x, out_c = [], [], []
    for gi, ((lams, X), (a, b, k)) in enumerate(zip(refined, clusters)):
        lams = lams.real
        if k > 1 and np.ptp(lams) <= 1e-10 * abs(lams[0]):
            X = _canonical_basis(X, seed)
        for j in range(k):
            out_l.append(complex(lams[j]))
            out_x.append(X[:, j])
            out_c.append(gi)
    out_r = list(_residuals(system, np.array(out_l), np.array(out_x).T)) if refine and out_l \
        else [0.0] * len(out_l)
    lam = np.array(out_l, dtype=complex)
    keep = np.flatnonzero((lam.real >= omega_lo) & (lam.real < omega_hi)) if lam.size \
        else np.zeros(0, dtype=int)
    return _result(system, lam, out_x, out_r, out_c, keep, counts, n_eval)


def _result(system: NodalSystem, lam, out_x, out_r, out_c, keep, counts, n_eval) -> EigenResult:
    """The :class:`EigenResult` of the eigenpairs ``keep`` of those collected."""
    n = system.size
    return EigenResult(
        omega=lam[keep],
        vectors=np.array(out_x).T[:, keep] if keep.size else np.zeros((n, 0), complex),
        residual=np.array(out_r)[keep] if keep.size else np.zeros(0),
        cluster=np.array(out_c)[keep] if keep.size else np.zeros(0, int),
        counts=counts, n_factorisations=n_eval)


def _ww_bisect(system: NodalSystem, iv: list, rtol: float) -> tuple[list, int]:
    """Bisect brackets ``(a, b, count(a), count(b))`` until narrower than ``rtol``."""
    done: list[tuple[float, float, int]] = []
    n_eval = 0
    for _ in range(80):
        wide = [t for t in iv if t[1] - t[0] > rtol * t[1]]
        done += [(a, b, int(cb - ca)) for a, b, ca, cb in iv if b - a <= rtol * b]
        if not wide:
            break
        mids = np.array([0.5 * (a + b) for a, b, _, _ in wide])
        cm = _ww_counts(system, mids)
        n_eval += mids.size
        iv = []
        for (a, b, ca, cb), m, cmid in zip(wide, mids, cm):
            cmid = int(min(max(cmid, ca), cb))   # rounding next to an eigenvalue
            if cmid > ca:
                iv.append((a, m, ca, cmid))
            if cb > cmid:
                iv.append((m, b, cmid, cb))
    else:  # pragma: no cover - 80 halvings reach any rtol above 1e-24
        raise SolverError("Wittrick-Williams bisection did not converge")
    return sorted(done), n_eval


def _ww_clusters(done: list) -> list[list]:
    """Brackets that touch (rounding next to a multiple eigenvalue can split its
    count between two neighbouring brackets) form one cluster ``[a, b, k]``."""
    clusters: list[list] = []
    for a, b, k in done:
        if clusters and a - clusters[-1][1] <= 1e-10 * b:
            clusters[-1][1] = b
            clusters[-1][2] += k
        else:
            clusters.append([a, b, k])
    return clusters


def _null_spaces(system: NodalSystem, clusters: list, rng: np.random.Generator) -> list:
    """Orthonormal bases ``(size, k)`` near the null space of ``K`` at each
    cluster's midpoint (inverse iteration; all matrices in one evaluation)."""
    import scipy.sparse.linalg as spl
    if not clusters:
        return []
    lams = np.array([0.5 * (a + b) for a, b, _ in clusters])
    Ms = system.matrices(lams * (1 + 4e-16) + 0j)
    out = []
    for (a, b, k), lam, M in zip(clusters, lams, Ms):
        try:
            lu = spl.splu(M)
        except RuntimeError:
            lu = spl.splu(system.matrix(complex(lam * (1 + 4e-14))))
        X = rng.standard_normal((system.size, k + 2))
        for _ in range(3):
            X = np.linalg.qr(lu.solve(X.astype(complex)))[0]
        _, _, Vh = np.linalg.svd(M @ X)
        out.append(np.linalg.qr(X @ Vh.conj().T[:, -k:])[0])
    return out


class _Singular(Exception):
    """The shift of a pencil step is an eigenvalue (``K`` exactly singular there)."""


def _pencil_steps(system: NodalSystem, centres: np.ndarray, bases: list) -> list:
    """One step of residual inverse iteration with the projected pencil, per cluster.

    For each centre ``c`` and basis ``X`` (size, k): ``Xn = orth(K(c)^-1
    K'(c) X)``, then the eigenpairs of ``Xn^T K Xn + mu Xn^T K' Xn``
    (Newton on the nonlinear Rayleigh functional of the symmetric ``K``).
    All clusters in one compiled evaluation (:mod:`pipefsi.solve.kernel`;
    bases padded with zero columns to the widest); a solve whose residual
    shows a nearly singular pivot block is repeated by a sparse LU with
    pivoting.  Returns per cluster ``(mu, Xn Y)``, None where the step fails,
    or :class:`_Singular` where ``K(c)`` is exactly singular.
    """
    import scipy.sparse.linalg as spl

    from .kernel import multiply, solve_chunk
    plan = system.elimination_plan
    V0, dV = system.source_values_and_derivatives(centres)
    k = max(X.shape[1] for X in bases)
    Xs = np.zeros((len(bases), system.size, k), dtype=complex)
    for j, X in enumerate(bases):
        Xs[j, :, :X.shape[1]] = X
    with np.errstate(all="ignore"):
        Xn, res = solve_chunk(plan, V0, multiply(plan, dV, Xs), pivoting=True)
    out: list = [None] * len(bases)
    for j in np.flatnonzero(~(res <= 1e-11)):
        try:
            Xn[j] = spl.splu(system.matrix(complex(centres[j]))).solve(
                multiply(plan, dV[j:j + 1], Xs[j:j + 1])[0])
        except RuntimeError:
            out[j] = _Singular()
    Q = np.zeros_like(Xs)
    for j, X in enumerate(bases):
        if out[j] is None and np.all(np.isfinite(Xn[j])):
            Q[j, :, :X.shape[1]] = np.linalg.qr(Xn[j][:, :X.shape[1]])[0]
    KQ, dKQ = multiply(plan, V0, Q), multiply(plan, dV, Q)
    for j, X in enumerate(bases):
        if out[j] is not None or not np.all(np.isfinite(Xn[j])):
            continue
        q = Q[j, :, :X.shape[1]]
        try:
            mu, Y = np.linalg.eig(np.linalg.solve(q.T @ dKQ[j, :, :X.shape[1]],
                                                  -(q.T @ KQ[j, :, :X.shape[1]])))
        except np.linalg.LinAlgError:
            continue
        out[j] = (mu, q @ Y)
    return out


def _rayleigh(system: NodalSystem, lam: complex, X: np.ndarray, real: bool = True):
    """Refine a cluster of eigenvalues and its basis: two steps of residual
    inverse iteration ``X <- K(lam)^-1 K'(lam) X`` (sparse LU with pivoting),
    each followed by the eigenvalues of the projected pencil
    ``X^T K(lam) X + mu X^T K'(lam) X`` (Newton on the nonlinear Rayleigh
    functional of the symmetric ``K``; quadratic convergence).

    Returns the refined eigenvalues and the rotated, normalised basis.  A
    step larger than ``1e-6 |lam|`` is not a correction and is not taken.
    """
    lam0 = complex(lam)
    lams = np.full(X.shape[1], lam0)
    for _ in range(2):
        step = _pencil_steps(system, np.array([complex(lam)]), [X])[0]
        if step is None or isinstance(step, _Singular):
            break
        mu, Xn = step
        if real:
            mu = mu.real
        if np.any(np.abs(lam + mu - lam0) > 1e-6 * abs(lam0)):
            break
        X, lams = Xn, lam + mu
        lam = complex(np.mean(lams))
    order = np.argsort(lams.real)
    X = X[:, order] / np.linalg.norm(X[:, order], axis=0)
    return lams[order], X


def _refine_cluster(system: NodalSystem, lam: np.ndarray, X: np.ndarray, gap: float = np.inf):
    """Newton steps of the nonlinear Rayleigh functional on a cluster of complex
    eigenvalues whose residual is above rounding (a contour-integral
    eigenvalue can be left off where a neighbour, or an element resonance,
    is close); kept where they lower the residuals and stay closer to the
    cluster than a third of ``gap``, the distance to the nearest other
    eigenvalue (so the refined value is the cell's own).  A pair already at
    rounding is not touched: with a large stiffness contrast the functional
    itself carries rounding of order ``eps * contrast``."""
    r_old = max(_matrix_residual(system, z, x) for z, x in zip(lam, X.T))
    if r_old <= _REFINE_ABOVE:
        return lam, X
    res = _newton_clusters(system, [(np.asarray(lam, dtype=complex), X)], iterations=8,
                           max_step=min(0.1, gap / (3 * max(abs(np.mean(lam)), 1e-300))))
    if res is None:
        lam2, X2 = _rayleigh(system, complex(np.mean(lam)), X, real=False)
    else:
        lam2, X2 = res[0]
    if np.max(np.abs(lam2 - np.mean(lam))) > gap / 3:
        return lam, X
    r_new = max(_matrix_residual(system, z, x) for z, x in zip(lam2, X2.T))
    return (lam2, X2) if r_new <= r_old else (lam, X)


def _canonical_basis(X: np.ndarray, seed: int) -> np.ndarray:
    """A basis of a repeated eigenvalue's eigenspace that depends only on the
    space: the projection of fixed (seeded) probe vectors, orthonormalised.
    Models that differ a little (a sweep) get nearby bases, so that modes of
    a multiplet keep their identity from one to the next."""
    V = np.random.default_rng(seed + 12345).standard_normal((X.shape[0], X.shape[1]))
    return np.linalg.qr(X @ (X.conj().T @ V))[0]


def _residuals(system: NodalSystem, lam: np.ndarray, X: np.ndarray) -> np.ndarray:
    """:func:`_matrix_residual` of many eigenpairs, the matrices in one evaluation."""
    if lam.size == 0:
        return np.zeros(0)
    out = np.empty(lam.size)
    for j, G in enumerate(system.matrices(np.asarray(lam, dtype=complex))):
        normG = abs(G).sum(axis=0).max()
        out[j] = np.linalg.norm(G @ X[:, j]) / (normG * np.linalg.norm(X[:, j]))
    return out


def _matrix_residual(system: NodalSystem, z: complex, x: np.ndarray) -> float:
    G = system.matrix(complex(z))
    normG = abs(G).sum(axis=0).max()
    return float(np.linalg.norm(G @ x) / (normG * np.linalg.norm(x)))


def _newton_clusters(system: NodalSystem, clusters: list, *, iterations: int = 8,
                     tol: float = 1e-13, floor_tol: float = 1e-8,
                     max_step: float = 0.1, real: bool = False) -> list | None:
    """Residual inverse iteration with the projected pencil on many clusters at once.

    ``clusters`` is a list of ``(lam (k,), X (size, k))``; every iteration
    evaluates ``K`` and ``dK/domega`` of all clusters in one batch.  Returns
    the converged clusters, or None where one does not converge (a step
    larger than ``max_step |lam|``, or no convergence in ``iterations``).
    Convergence: a step below ``tol |lam|``, or -- where the rounding of an
    ill-conditioned eigenvalue stops the steps from shrinking -- below
    ``floor_tol |lam|`` after all iterations.
    """
    cl = [(np.asarray(lam, dtype=complex), X) for lam, X in clusters]
    active = list(range(len(cl)))
    last = np.zeros(len(cl))
    for _ in range(iterations):
        if not active:
            return cl
        centres = np.array([complex(np.mean(cl[i][0])) for i in active])
        steps = _pencil_steps(system, centres, [cl[i][1] for i in active])
        still = []
        for j, i in enumerate(active):
            lam, X = cl[i]
            step = steps[j]
            if isinstance(step, _Singular):      # exactly at the eigenvalue: converged
                continue
            if step is None:
                return None
            mu, Xn = step
            c = centres[j]
            if real:
                mu, c = mu.real + 0j, complex(c.real)
            if np.any(np.abs(mu) > max_step * abs(c)):
                return None
            order = np.argsort((c + mu).real)
            Xn = Xn[:, order]
            new = c + mu[order]
            # the change of the cluster's eigenvalues (a cluster that damping
            # splits keeps its members apart from the centre)
            last[i] = np.max(np.abs(new - np.sort_complex(lam) if lam.size == new.size
                                    else mu)) / abs(c)
            cl[i] = (new, Xn / np.linalg.norm(Xn, axis=0))
            if last[i] > tol:
                still.append(i)
        active = still
    return cl if all(last[i] <= floor_tol for i in active) else None


def _region_count(system: NodalSystem, lo: float, hi: float, y0: float, tan_max: float,
                  seed: int) -> tuple[int, int]:
    """Number of eigenvalues in ``lo <= Re < hi, y0 <= Im <= tan_max Re`` (argument
    principle on the boundary; :class:`_NearEigenvalue` if one lies on it), and
    the number of points evaluated."""
    s = _Sampler(system, real=False, rng=np.random.default_rng(seed))
    corners = [complex(lo, y0), complex(hi, y0), complex(hi, tan_max * hi), complex(lo, tan_max * lo),
               complex(lo, y0)]
    segs = []
    for a, b in zip(corners[:-1], corners[1:]):
        # long edges in pieces no longer than a tenth of the band (16 nodes each;
        # the bisection adds points wherever the phase turns faster; a third of
        # the band was measured to alias -- System 1 to 1 kHz counted 39 of 46)
        n = max(1, int(math.ceil(abs(b - a) / (0.1 * (hi - lo)))))
        pts = [a + (b - a) * i / n for i in range(n + 1)]
        segs += list(zip(pts[:-1], pts[1:]))
    wind = sum(s._windings(segs, strict=False))
    k = wind / (2 * math.pi)
    if abs(k - round(k)) > 1e-6:
        raise SolverError(f"argument principle gave a non-integer count {k}")
    return int(round(k)), s.n_lu


def damped_by_continuation(system_at: Callable[[float], NodalSystem], omega_lo: float,
                           omega_hi: float, *, max_damping_ratio: float = 0.5, seed: int = 0,
                           steps: Sequence[float] = (0.25, 0.5, 0.75, 1.0),
                           progress: Callable[[int, int], None] | None = None
                           ) -> EigenResult | None:
    """Natural frequencies of a damped model followed from its conservative one.

    1. The conservative model (every dissipation times 0) is solved exactly
       by Wittrick-Williams (:func:`undamped_eigenvalues`), somewhat beyond
       the band.
    2. Each eigenvalue (each multiplet with its eigenspace) is followed as
       the dissipation grows to its value in ``steps``, by residual inverse
       iteration with the projected pencil (:func:`_newton_clusters`), all
       clusters in one batch per iteration.
    3. The result is certified: the argument principle on the boundary of
       the searched region (band times damping ratio up to
       ``max_damping_ratio``) must count exactly the eigenvalues found in
       it, all distinct.

    Returns None when any of this fails (a step that does not converge,
    eigenvalues that meet, a count that differs, an eigenvalue on the
    region's boundary): the caller then uses the cell algorithm of
    :func:`eigenvalues_in_band`, which needs no starting values.
    ``progress(done, total)`` is called after each stage.
    """
    total = len(steps) + 2

    def tick(k: int) -> None:
        if progress is not None:
            progress(k, total)
    tan_max = math.tan(math.asin(min(max_damping_ratio, 0.99)))
    floor = 1e-4 * omega_hi
    lo = max(omega_lo, floor)
    s0 = system_at(0.0)
    und = undamped_eigenvalues(s0, 0.0, 1.3 * omega_hi, seed=seed, rtol=1e-4, refine=False)
    n_eval = und.n_factorisations
    tick(1)
    clusters = []
    for c in np.unique(und.cluster):
        idx = np.flatnonzero(und.cluster == c)
        clusters.append((und.omega[idx].astype(complex), und.vectors[:, idx]))
    system = s0
    t_done, todo, halvings = 0.0, list(steps), 0
    while todo:
        t = todo[0]
        trial = _newton_clusters(system_at(t), clusters)
        if trial is None:
            # a step too long for Newton: halve it (at most 12 times in all)
            halvings += 1
            if halvings > 12:
                log.debug("continuation: no convergence at t = %g", t)
                return None
            todo.insert(0, 0.5 * (t_done + t))
            continue
        clusters, t_done = trial, todo.pop(0)
        system = system_at(t_done)
        if t_done in steps:
            tick(2 + list(steps).index(t_done))
    lam = np.concatenate([c[0] for c in clusters]) if clusters else np.zeros(0, complex)
    # distinct: two starting values must not have met one eigenvalue
    if lam.size > 1:
        d = np.abs(lam[:, None] - lam[None, :]) + np.diag(np.full(lam.size, np.inf))
        same = d < 1e-8 * np.abs(lam)[:, None]
        groups = [i for i in range(len(clusters)) for _ in clusters[i][0]]
        if any(same[i, j] and groups[i] != groups[j] for i in range(lam.size)
               for j in range(lam.size)):
            log.debug("continuation: two eigenvalues met")
            return None
    w0 = (omega_hi - lo) / 8
    y0 = -0.5 * w0
    # the region's sides in gaps of the spectrum (the band ends move outward,
    # the floor inward), the slanted top clear of eigenvalues
    lo_c, hi_c, tan_c = lo, omega_hi, tan_max
    for _ in range(8):
        near_lo = np.abs(lam.real - lo_c) < 0.02 * w0
        near_hi = np.abs(lam.real - hi_c) < 0.02 * w0
        near_top = np.abs(lam.imag - tan_c * lam.real) < 0.02 * w0
        if not (near_lo.any() or near_hi.any() or near_top.any()):
            break
        if near_lo.any():
            lo_c = max(0.5 * lo_c, lo_c - 0.05 * w0) if lo_c > floor else lo_c + 0.05 * w0
        if near_hi.any():
            hi_c += 0.05 * w0
        if near_top.any():
            tan_c *= 1.03
    try:
        k, n_ph = _region_count(system, lo_c, hi_c, y0, tan_c, seed)
    except _NearEigenvalue:
        log.debug("continuation: an eigenvalue on the region's boundary")
        return None
    n_eval += n_ph + sum(8 * 5 for _ in clusters)
    tick(total)
    inside = (lam.real >= lo_c) & (lam.real < hi_c) & (lam.imag <= tan_c * lam.real) & (lam.imag >= y0)
    if int(np.count_nonzero(inside)) != k:
        log.debug("continuation: %d eigenvalues found, %d counted", np.count_nonzero(inside), k)
        return None
    out_l, out_x, out_c = [], [], []
    for gi, (lc, X) in enumerate(clusters):
        for j in range(lc.size):
            out_l.append(lc[j])
            out_x.append(X[:, j])
            out_c.append(gi)
    lam = np.array(out_l, dtype=complex)
    out_r = list(_residuals(system, lam, np.array(out_x).T)) if lam.size else []
    if out_r and max(out_r) > _RESIDUAL_OK:
        log.debug("continuation: residual %.2e", max(out_r))
        return None
    keep = np.flatnonzero((lam.real >= omega_lo) & (lam.real < omega_hi)
                          & (lam.imag <= tan_max * lam.real * (1 + 1e-12))) if lam.size \
        else np.zeros(0, dtype=int)
    keep = keep[np.argsort(lam.real[keep], kind="stable")]
    return _result(system, lam, out_x, out_r, out_c, keep, [(lo_c, hi_c, k)], n_eval)


def eigenvalues_in_band(system: NodalSystem, omega_lo: float, omega_hi: float, *,
                        damped: bool, max_damping_ratio: float = 0.5,
                        seed: int = 0, growing: bool = False,
                        progress: Callable[[int, int], None] | None = None) -> EigenResult:
    """All eigenvalues of ``G`` with ``omega_lo <= Re omega < omega_hi``.

    Parameters
    ----------
    system : NodalSystem
        Built for ``omega_max`` at least the largest ``|omega|`` of the cells.
    omega_lo, omega_hi : float
        Band of the real part [rad/s], ``0 <= omega_lo < omega_hi``.
    damped : bool
        Whether eigenvalues may leave the real axis.  If not, ``G`` must have
        real coefficients (``G(conj z) = conj G(z)``), which halves the work.
        If so, the searched region is ``Im omega <= tan(asin(max_damping_ratio)) Re omega``
        (damping ratio at most ``max_damping_ratio``); eigenvalues found
        beyond it are dropped, so the result does not depend on the cells.
    max_damping_ratio : float
        Largest damping ratio searched for (damped models only).
    seed : int
        Seed of Beyn's random probing matrix (no effect beyond rounding).
    growing : bool
        The model is not passive (mean flow: gyroscopic and circulatory
        terms, ``K`` neither Hermitian nor conjugate-symmetric), so modes may
        grow: the cells reach as far below the real axis as above it, the
        region is ``|Im omega| <= tan(asin(max_damping_ratio)) Re omega`` and
        a growing approximation is not taken for a spoilt quadrature.
        Requires ``damped=True`` (no mirror of the lower half-plane).
    progress : callable, optional
        ``progress(done, total)`` after each cell (the total grows when cells split).

    Returns
    -------
    EigenResult
    """
    if growing and not damped:
        raise ValueError("growing=True needs damped=True (no mirror of the lower half-plane)")
    if not damped:
        return undamped_eigenvalues(system, omega_lo, omega_hi, seed=seed)
    if not (0 <= omega_lo < omega_hi):
        raise SolverError(f"invalid band [{omega_lo}, {omega_hi}]")
    rng = np.random.default_rng(seed)
    s = _Sampler(system, real=not damped, rng=rng)
    width0 = (omega_hi - omega_lo) / 8
    floor = 1e-4 * omega_hi          # below: rigid-body modes, not searched
    lo = max(omega_lo, floor)
    edges = [lo]
    x = lo
    while 2 * x < min(width0, omega_hi):
        x *= 2
        edges.append(x)
    n_main = max(1, int(math.ceil((omega_hi - x) / width0 - 1e-9)))
    edges += list(np.linspace(x, omega_hi, n_main + 1)[1:])
    tan_max = math.tan(math.asin(min(max_damping_ratio, 0.99)))

    def make_cell(a: float, b: float) -> _Cell:
        w = b - a
        y1 = max(0.5 * w, tan_max * b) if damped else 0.5 * w
        return _Cell(float(a), float(b), -y1 if growing else -0.5 * w, y1)

    pending = [make_cell(a, b) for a, b in zip(edges[:-1], edges[1:])]
    _prefetch(s, pending, damped)
    done: list[tuple[_Cell, int, np.ndarray]] = []
    moves = 0
    rounds = 0
    while True:
        while pending:
            cell = pending[0]
            last_lam: np.ndarray = np.zeros(0, dtype=complex)
            try:
                parts = []
                negative = False
                for sub in cell.stack(damped):
                    ks, A0, A1 = _cell_moments(s, sub)
                    if ks < 0:
                        if cell.strict:
                            raise SolverError(f"negative eigenvalue count {ks} in [{cell.x0 / 2 / math.pi:.6g}, "
                                              f"{cell.x1 / 2 / math.pi:.6g}] Hz")
                        negative = True   # a phase step was aliased: count again, strictly
                        break
                    parts.append((sub, ks, A0, A1))
                if negative:
                    pending[0] = _Cell(cell.x0, cell.x1, cell.y0, cell.y1, strict=True,
                                       shift=cell.shift, tries=cell.tries)
                    continue
                k = sum(p[1] for p in parts)
                if k > _MAX_CELL_COUNT:
                    if cell.x1 - cell.x0 < 1e-4 * width0:
                        raise SolverError(
                            f"{k} eigenvalues within {(cell.x1 - cell.x0) / (2 * math.pi):.3g} Hz near "
                            f"{cell.x0 / (2 * math.pi):.6g} Hz: more than {_MAX_CELL_COUNT} coincident "
                            "natural frequencies are not supported")
                    mid = 0.5 * (cell.x0 + cell.x1)
                    pending[:1] = [make_cell(cell.x0, mid), make_cell(mid, cell.x1)]
                    continue
                lam_parts, vec_parts = [], []
                recount = False
                unexplained = False
                w = cell.x1 - cell.x0
                for sub, ks, A0, A1 in parts:
                    if ks or not cell.strict:
                        sv = np.linalg.svd(A0, compute_uv=False)
                        rank_hint = int(np.sum(sv > _RANK_GAP * sv[0])) if sv[0] > 0 else 0
                        if rank_hint > ks and not cell.strict:
                            log.debug("strict recount of [%g, %g]: rank %d > count %d",
                                      cell.x0, cell.x1, rank_hint, ks)
                            recount = True
                            break
                        if rank_hint > ks:
                            # the count stands: an eigenvalue outside, close to an edge,
                            # pollutes the moments; move the edge away from the nearest known one
                            known = [z for _, _, lam_d, _ in done for z in lam_d]
                            near = [z for z in known if min(abs(z.real - cell.x0), abs(z.real - cell.x1))
                                    < min(_EDGE_CLEARANCE, 0.5 / (ks + 1)) * w]
                            if near and moves < 50:
                                raise _NearEigenvalue(min(near, key=lambda z: min(
                                    abs(z.real - cell.x0), abs(z.real - cell.x1))))
                            unexplained = True
                    if ks:
                        c = complex(0.5 * (sub.x0 + sub.x1), 0.0 if s.real else 0.5 * (sub.y0 + sub.y1))
                        rad = 0.5 * abs(complex(sub.x1 - sub.x0, sub.y1 - sub.y0))
                        lam_s, vec_s, _ = _beyn_from_moments(A0, (A1 - c * A0) / rad, ks, c, rad)
                        last_lam = lam_s
                        if not growing and np.any(lam_s.imag < -1e-6 * np.abs(lam_s)):
                            unexplained = True  # a passive model has no growing modes: a spoilt quadrature
                        # clearance relative to the cell, or to the mean spacing in dense spectra
                        margin = min(_EDGE_MARGIN, 0.3 / (ks + 1)) * w
                        for z in lam_s:
                            if abs(z.real - cell.x0) < margin or abs(z.real - cell.x1) < margin:
                                raise _NearEigenvalue(z)
                            hm = _EDGE_MARGIN * (sub.y1 - sub.y0)
                            inner_edge = ((sub.y0 > cell.y0 and abs(z.imag - sub.y0) < hm)
                                          or (sub.y1 < cell.y1 and abs(z.imag - sub.y1) < hm))
                            if inner_edge or not sub.contains(z):
                                if cell.x0 <= z.real < cell.x1 and cell.y0 <= z.imag < cell.y1:
                                    raise _NearLevel(z)
                                raise _NearEigenvalue(z)
                        lam_parts.append(lam_s)
                        vec_parts.append(vec_s)
                if recount:
                    pending[0] = _Cell(cell.x0, cell.x1, cell.y0, cell.y1, strict=True, shift=cell.shift)
                    continue
                if unexplained and moves < 60:
                    # moments spoilt by an eigenvalue near an edge we cannot name: shift the
                    # levels of a stacked column, else halve the column
                    moves += 1
                    if len(parts) > 1 and cell.tries < 2:
                        pending[0] = _Cell(cell.x0, cell.x1, cell.y0, cell.y1, strict=True,
                                           shift=(cell.shift + 0.29) % 0.8 - 0.4, tries=cell.tries + 1)
                    elif w > 1e-3 * width0:
                        mid = cell.x0 + 0.47 * w
                        pending[:1] = [make_cell(cell.x0, mid), make_cell(mid, cell.x1)]
                    else:
                        unexplained = False
                    if unexplained:
                        continue
                lam = np.concatenate(lam_parts) if lam_parts else np.zeros(0, dtype=complex)
                vecs = (np.concatenate(vec_parts, axis=1) if vec_parts
                        else np.zeros((s.system.size, 0), dtype=complex))
            except _NearLevel:
                # an eigenvalue sits on a level between stacked cells: shift the levels
                moves += 1
                if moves > 100:
                    raise SolverError("could not place contours away from eigenvalues") from None
                pending[0] = _Cell(cell.x0, cell.x1, cell.y0, cell.y1, strict=cell.strict,
                                   shift=(cell.shift + 0.29) % 0.8 - 0.4, tries=cell.tries)
                continue
            except _NearEigenvalue as exc:
                moves += 1
                if moves > 200:
                    raise SolverError("could not place contours away from eigenvalues") from None
                known = [z for _, _, lam_d, _ in done for z in lam_d] + list(last_lam)
                w = cell.x1 - cell.x0
                if moves % 6 == 5 and w > 1e-3 * width0:
                    # edges keep landing next to eigenvalues (a dense spectrum): halve the
                    # cell at a gap, which also halves the clearance it needs
                    mid = _best_cut(0.5 * (cell.x0 + cell.x1), cell.x0 + 0.3 * w, cell.x1 - 0.3 * w, known)
                    pending[:1] = [make_cell(cell.x0, mid), make_cell(mid, cell.x1)]
                    continue
                _move_edge(pending, done, exc.z, make_cell, floor, known)
                continue
            pending.pop(0)
            done.append((cell, k, lam, vecs))
            if progress is not None:
                progress(len(done), len(done) + len(pending))
        done.sort(key=lambda ck: ck[0].x0)
        for (c0, *_), (c1, *_) in zip(done[:-1], done[1:]):
            if c0.x1 > c1.x0 + 1e-12 * (c1.x1 - c1.x0):
                raise SolverError(f"internal: cells [{c0.x0:g}, {c0.x1:g}] and [{c1.x0:g}, {c1.x1:g}] "
                                  "rad/s overlap")
        approx = np.array([z for _, _, lam, _ in done for z in lam], dtype=complex)
        approx_vecs = [x for _, _, _, X in done for x in X.T]
        owner = [ci for ci, (_, _, lam, _) in enumerate(done) for _ in lam]
        found: list[tuple[np.ndarray, np.ndarray]] = []
        failure: _IsolationFailure | None = None
        try:
            for lam_g, X_g in _refine(s, approx, approx_vecs, width0, floor):
                found.append((lam_g, X_g))
        except _IsolationFailure as exc:
            failure = exc
        refined = np.array([z for lam_g, _ in found for z in lam_g], dtype=complex)
        if s.real:
            refined = refined.real.astype(complex)
        # Each cell must hold exactly as many refined eigenvalues as it counted:
        # a poor pass-1 approximation can lead a circle to an eigenvalue of another
        # cell (or outside every cell) while one of its own is never found.
        bad = set() if failure is None else {owner[i] for i in failure.members}
        for ci, (c, k, _, _) in enumerate(done):
            inside = int(np.count_nonzero((refined.real >= c.x0) & (refined.real < c.x1)
                                          & (refined.imag >= c.y0) & (refined.imag < c.y1)))
            if inside != k and (failure is None or inside > k):
                bad.add(ci)   # (after a failure, cells still short may be waiting for the rest)
        if not bad:
            break
        rounds += 1
        known = list(refined) + list(approx)
        for ci in sorted(bad, reverse=True):
            c = done.pop(ci)[0]
            w = c.x1 - c.x0
            if rounds > _MAX_ROUNDS or w <= 1e-3 * width0:
                if failure is not None:
                    raise SolverError(str(failure)) from None
                raise SolverError(f"the eigenvalues found in [{c.x0 / (2 * math.pi):.6g}, "
                                  f"{c.x1 / (2 * math.pi):.6g}] Hz do not match its count")
            log.debug("round %d: re-solving [%g, %g] in halves", rounds, c.x0, c.x1)
            mid = _best_cut(0.5 * (c.x0 + c.x1), c.x0 + 0.3 * w, c.x1 - 0.3 * w, known)
            pending += [make_cell(c.x0, mid), make_cell(mid, c.x1)]
        pending.sort(key=lambda c: c.x0)
    out_l, out_x, out_r, out_c = [], [], [], []
    every = np.concatenate([lam for lam, _ in found]) if found else np.zeros(0, complex)
    for gi, (lam, X) in enumerate(found):
        X = _polish_vectors(s, lam, X)
        if s.real:
            lam = lam.real.astype(complex)  # conservative model: eigenvalues are real
        else:
            rest = np.array([z for z in every if np.min(np.abs(z - lam)) > 1e-12 * abs(z)])
            gap = float(np.min(np.abs(rest - np.mean(lam)))) if rest.size else np.inf
            lam, X = _refine_cluster(s.system, lam, X, gap)
        for j in range(lam.shape[0]):
            out_l.append(lam[j])
            out_x.append(X[:, j])
            out_r.append(_residual(s, lam[j], X[:, j]))
            out_c.append(gi)
    lam = np.array(out_l, dtype=complex)
    if lam.size:
        # the searched region, independent of how the cells were laid out
        in_region = (lam.real >= omega_lo) & (lam.real < omega_hi)
        if damped:
            in_region &= lam.imag <= tan_max * lam.real * (1 + 1e-12)
        if growing:
            in_region &= -lam.imag <= tan_max * lam.real * (1 + 1e-12)
        keep = np.flatnonzero(in_region)
        idx = keep[np.argsort(lam.real[keep], kind="stable")]
    else:
        idx = np.zeros(0, dtype=int)
    return _result(system, lam, out_x, out_r, out_c, idx,
                   [(c.x0, c.x1, k) for c, k, _, _ in done], s.n_lu)
