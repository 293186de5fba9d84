"""Complete natural frequencies of ``G(omega)``: counted, then computed.

Pipeline (docs/theory.md#numerical-method; docs/solver.md):

1. The band ``[omega_lo, omega_hi]`` is cut into rectangular cells in the
   complex ``omega`` plane, graded towards 0 so that rigid-body eigenvalues
   at ``omega = 0`` stay far from every contour.
2. Per cell, the **argument principle** counts the eigenvalues inside: the
   phase of ``det G`` (from the sparse LU: ``prod diag U`` and the parities
   of its row and column permutations) is followed along the boundary,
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
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse.linalg as spl

from pipefsi.errors import SolverError
from .system import GlobalSystem

__all__ = ["EigenResult", "eigenvalues_in_band", "logdet"]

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


def _parity(p: np.ndarray) -> int:
    """Sign of a permutation, by cycle labelling with pointer doubling."""
    p = np.asarray(p, dtype=np.int64)
    n = p.shape[0]
    label = np.arange(n)
    q = p.copy()
    for _ in range(max(1, int(math.ceil(math.log2(max(n, 2)))) + 1)):
        label = np.minimum(label, label[q])
        q = q[q]
    cycles = int(np.count_nonzero(label == np.arange(n)))
    return -1 if (n - cycles) % 2 else 1


def logdet(lu) -> complex:
    """``log det`` of a matrix from its scipy SuperLU factorisation (complex)."""
    dU = lu.U.diagonal()
    s = _parity(lu.perm_r) * _parity(lu.perm_c)
    with np.errstate(divide="ignore"):
        val = np.sum(np.log(dU.astype(complex)))
    if s < 0:
        val += 1j * math.pi
    return complex(val)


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

    def __init__(self, system: GlobalSystem, real: bool, rng: np.random.Generator) -> None:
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

    def lus(self, zs):
        zs = np.atleast_1d(np.asarray(zs, dtype=complex))
        data = self.system.values(zs)
        for i in range(zs.shape[0]):
            self.n_lu += 1
            try:
                yield spl.splu(self.system.matrix(None, data[i]))
            except RuntimeError:
                yield None  # exactly singular: zs[i] is an eigenvalue

    def _phase_of(self, z: complex, lu) -> float:
        if lu is None:
            raise _NearEigenvalue(z)
        ld = logdet(lu)
        if not np.isfinite(ld.real):
            raise _NearEigenvalue(z)
        self._phase[z] = ld.imag
        return ld.imag

    def phases(self, zs) -> list[float]:
        zs = [complex(z) for z in zs]
        todo = [z for z in zs if z not in self._phase]
        for z, lu in zip(todo, self.lus(todo)):
            self._phase_of(z, lu)
        return [self._phase[z] for z in zs]

    def edge(self, z0: complex, z1: complex, strict: bool = False) -> _EdgeData:
        """Phase change and Beyn moments along the segment z0 -> z1 (cached)."""
        key = (z0, z1, strict)
        if key in self._edges:
            return self._edges[key]
        rkey = (z1, z0, strict)
        if rkey in self._edges:
            e = self._edges[rkey]
            return _EdgeData(-e.winding, -e.S0, -e.S1)
        base = self._edges.get((z0, z1, False))
        dz = z1 - z0
        nodes = z0 + _GL_T * dz
        if base is None:
            S0 = np.zeros(self.V.shape, dtype=complex)
            S1 = np.zeros(self.V.shape, dtype=complex)
            for z, wgt, lu in zip(nodes, _GL_W, self.lus(nodes)):
                self._phase_of(complex(z), lu)
                X = lu.solve(self.V)
                S0 += (0.5 * wgt * dz) * X
                S1 += (0.5 * wgt * dz * z) * X
        else:
            S0, S1 = base.S0, base.S1
        ts = [0.0] + list(_GL_T) + [1.0]
        ph = self.phases([z0 + t * dz for t in ts])
        total = 0.0
        level = [(ts[i], ph[i], ts[i + 1], ph[i + 1]) for i in range(len(ts) - 1)]
        depth = 0
        while level:
            if not strict:
                keep = []
                for ta, pa, tb, pb in level:
                    d = _wrap(pb - pa)
                    if abs(d) < _PHASE_STEP:
                        total += d
                    else:
                        keep.append((ta, pa, tb, pb))
                level = keep
                if not level:
                    break
            if depth >= _MAX_DEPTH:
                ta, _, tb, _ = level[0]
                raise _NearEigenvalue(z0 + 0.5 * (ta + tb) * dz)
            mids = [0.5 * (ta + tb) for ta, _, tb, _ in level]
            pms = self.phases([z0 + tm * dz for tm in mids])   # one batch per level
            nxt = []
            for (ta, pa, tb, pb), tm, pm in zip(level, mids, pms):
                d1, d2 = _wrap(pm - pa), _wrap(pb - pm)
                if strict and abs(d1) < _PHASE_STEP and abs(d2) < _PHASE_STEP:
                    total += d1 + d2
                    continue
                nxt += [(ta, pa, tm, pm), (tm, pm, tb, pb)]
            level = nxt
            depth += 1
        e = _EdgeData(total, S0, S1)
        self._edges[key] = e
        return e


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


def _cell_moments(s: _Sampler, cell: _Cell) -> tuple[int, np.ndarray, np.ndarray]:
    """Eigenvalue count and raw Beyn moments int z^p G^-1 V dz / (2 pi j), p = 0, 1."""
    pts = cell.path(s.real)
    wind = 0.0
    S0 = np.zeros(s.V.shape, dtype=complex)
    S1 = np.zeros(s.V.shape, dtype=complex)
    for a, b in zip(pts[:-1], pts[1:]):
        e = s.edge(a, b, cell.strict)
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
    A0 = np.zeros(s.V.shape, dtype=complex)
    A1 = np.zeros(s.V.shape, dtype=complex)
    ph = []
    try:
        for zj, wj, lu in zip(z, w, s.lus(z)):
            ph.append(s._phase_of(complex(zj), lu))
            X = lu.solve(s.V)
            A0 += wj * X
            A1 += (wj * (zj - c) / r) * X
    except _NearEigenvalue:
        return -1, None, None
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
        lu = next(s.lus([lam[i]]))
        if lu is None:  # exactly singular in floating point: step off by a rounding unit
            lu = next(s.lus([lam[i] + 4e-16 * max(abs(lam[i]), 1e-300)]))
        Y = X0 if lu is None else lu.solve(X0)
        Y = np.linalg.qr(Y)[0] if np.all(np.isfinite(Y)) else X0
        r0 = max(_residual(s, lam[i], x) for x in X0.T)
        r1 = max(_residual(s, lam[i], x) for x in Y.T)
        out[:, same] = Y if r1 <= r0 else X0
    return out


def _residual(s: _Sampler, z: complex, x: np.ndarray) -> float:
    G = s.system.matrix(z)
    normG = abs(G).sum(axis=0).max()
    return float(np.linalg.norm(G @ x) / (normG * np.linalg.norm(x)))


@dataclass
class EigenResult:
    """Eigenvalues (complex angular frequencies) and scaled eigenvectors of G.

    ``omega`` has shape ``(k,)``, ``vectors`` ``(size, k)`` (scaled unknowns;
    convert with :meth:`GlobalSystem.station_states`), ``residual`` ``(k,)``,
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


def eigenvalues_in_band(system: GlobalSystem, omega_lo: float, omega_hi: float, *,
                        damped: bool, max_damping_ratio: float = 0.5,
                        seed: int = 0) -> EigenResult:
    """All eigenvalues of ``G`` with ``omega_lo <= Re omega < omega_hi``.

    Parameters
    ----------
    system : GlobalSystem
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

    Returns
    -------
    EigenResult
    """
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
        return _Cell(float(a), float(b), -0.5 * w, y1)

    pending = [make_cell(a, b) for a, b in zip(edges[:-1], edges[1:])]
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
                        if np.any(lam_s.imag < -1e-6 * np.abs(lam_s)):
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
    for gi, (lam, X) in enumerate(found):
        X = _polish_vectors(s, lam, X)
        if s.real:
            lam = lam.real.astype(complex)  # conservative model: eigenvalues are real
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
        keep = np.flatnonzero(in_region)
        idx = keep[np.argsort(lam.real[keep], kind="stable")]
    else:
        idx = np.zeros(0, dtype=int)
    n = system.size
    return EigenResult(
        omega=lam[idx],
        vectors=np.array(out_x).T[:, idx] if idx.size else np.zeros((n, 0), complex),
        residual=np.array(out_r)[idx] if idx.size else np.zeros(0),
        cluster=np.array(out_c)[idx] if idx.size else np.zeros(0, int),
        counts=[(c.x0, c.x1, k) for c, k, _, _ in done], n_factorisations=s.n_lu)
