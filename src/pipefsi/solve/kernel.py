"""Compiled block elimination of the node system, one frequency at a time.

:class:`~pipefsi.solve.nodal.Factorisation` eliminates the blocks of
``K(omega)`` with NumPy, vectorised over a chunk of frequencies: every block
operation is one batched LAPACK or ``matmul`` call.  On this problem those
calls cost about 1-8 us per small matrix (an inverse of a 7x7 or 9x9
complex block), so a forced response could not go below a few
microseconds per element and frequency, whatever the chunk size.  This
module runs the same elimination compiled with numba, frequency by
frequency, in a work buffer of one frequency that stays in cache:

1. scatter the segments' local end-stiffness nonzeros and the point terms
   into the flat block storage (the same map as
   :meth:`NodalSystem._flat <pipefsi.solve.nodal.NodalSystem>`, read from
   the group values, so equal segments are computed once);
2. LU-factorise each pivot block in the minimum-degree order, with partial
   pivoting inside the block, and form the Schur complements of its
   neighbours (skipping zero multipliers: the off-diagonal blocks are
   sparse);
3. forward and back substitution for the right-hand sides;
4. the relative residual ``|K x - b|_inf / (|K|_inf |x|_inf + |b|_inf)``
   from the unfactorised values, so that the caller can solve a frequency
   again with a sparse LU with full partial pivoting where a pivot block
   was nearly singular (no pivoting across blocks).

The plan (offsets of every block, fill-in included, and the elimination
steps) is built once per :class:`NodalSystem` by :func:`elimination_plan`.

A complex symmetric ``K`` (a model at rest) has a second, faster path, the
default of :func:`solve_chunk` there: a sparse ``L D L^T`` with diagonal
pivots on the scalar pattern (:class:`SparseLDLPlan`, its symbolic factor
found once), eight frequencies side by side as SIMD values
(:mod:`pipefsi.solve._simd`), every solution refined once where its
residual asks for it and flagged for the pivoted solve where a pivot was
tiny.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["EliminationPlan", "SparseLDLPlan", "elimination_plan", "clear_plan_cache",
           "LDLWorkspace", "ldl_lanes", "solve_chunk", "multiply", "work_bytes"]


@dataclass(frozen=True)
class EliminationPlan:
    """Everything the compiled elimination needs, as flat integer arrays.

    Attributes
    ----------
    size : int
        Number of unknowns.
    flat_size : int
        Length of the flat block storage, fill-in blocks included.
    perm : (size,) int
        Unknown at each position of the block-ordered vector (block ``b``
        occupies positions ``ustart[b] : ustart[b] + bsize[b]``).
    bsize, ustart : (n_blocks,) int
    order, off_pp : (n_steps,) int
        Block eliminated at each step and the offset of its diagonal block.
    nbr_ptr : (n_steps + 1,) int
        Neighbours of step ``s`` are ``nbr_blk[nbr_ptr[s]:nbr_ptr[s+1]]``,
        with the offsets ``off_pj`` (block row of the pivot) and ``off_jp``
        (block column) of each.
    upd_ptr, upd_off : int
        Offsets of the Schur-complement targets ``(i, j)`` of step ``s``,
        ``len(nbrs)**2`` of them in row-major order over the neighbours.
    pair_i, pair_j, pair_off : (n_pairs,) int
        The nonzero blocks of the unfactorised ``K`` (for the residual).
    scatter_tgt, scatter_src : (nnz,) int
    scatter_w : (nnz,) complex
        ``flat[tgt] += w * values[src]``: the assembly map.
    """

    size: int
    flat_size: int
    perm: np.ndarray
    bsize: np.ndarray
    ustart: np.ndarray
    order: np.ndarray
    off_pp: np.ndarray
    nbr_ptr: np.ndarray
    nbr_blk: np.ndarray
    off_pj: np.ndarray
    off_jp: np.ndarray
    upd_ptr: np.ndarray
    upd_off: np.ndarray
    pair_i: np.ndarray
    pair_j: np.ndarray
    pair_off: np.ndarray
    scatter_tgt: np.ndarray
    scatter_src: np.ndarray
    scatter_w: np.ndarray
    ldl: "SparseLDLPlan | None" = None


@dataclass(frozen=True)
class SparseLDLPlan:
    """Symbolic sparse ``L D L^T`` of a complex symmetric ``K`` (the default
    path of :func:`solve_chunk` for a symmetric plan).

    Attributes
    ----------
    perm : (size,) int
        Unknown at each position of the elimination order (the block order
        of :class:`EliminationPlan`, each block's unknowns with a
        structurally zero diagonal last).
    Ap, Ai : int arrays
        CSR pattern of the upper triangle of ``K`` in that order (columns
        sorted; ``K`` is symmetric).
    Lp, Li : int arrays
        Columns of the unit lower factor (rows below the diagonal, sorted).
    Rp, Rj, Rk : int arrays
        Row structure of the factor: for row ``b`` the columns ``j`` with
        ``L[b, j] != 0`` and the position of that entry in ``Li``.
    Pp, Pt : int arrays
        Its panels (:func:`~pipefsi.solve._kernel_impl.ldl_panels`): runs of
        columns with the same rows from ``b`` down, applied together.
    src : (n_terms,) int
        The assembly map's terms on and above the diagonal, grouped by their
        CSR entry: positions in the source values.
    qptr : (nnz + 1,) int
        The terms of CSR entry ``q`` are ``qptr[q]:qptr[q+1]``.
    weights : (n_terms,) float
        Their weights (real: rotations and scales).
    """

    perm: np.ndarray
    Ap: np.ndarray
    Ai: np.ndarray
    Lp: np.ndarray
    Li: np.ndarray
    Rp: np.ndarray
    Rj: np.ndarray
    Rk: np.ndarray
    Pp: np.ndarray
    Pt: np.ndarray
    src: np.ndarray
    weights: np.ndarray
    qptr: np.ndarray

    @property
    def factor_nnz(self) -> int:
        """Entries of ``L`` below the diagonal."""
        return int(self.Li.size)


def _zero_diagonals_last(block_unknowns, pairs: dict, tgt: np.ndarray):
    """Order each block's unknowns so that those with a structurally zero
    diagonal (no assembly term: the pressure, a Lagrange-like unknown of the
    liquid volumes) come after the others, which they couple to: eliminated
    last, they have filled in (the symmetric path takes diagonal pivots).

    Returns the new ``block_unknowns`` and the map of old flat positions to new.
    """
    hit = np.zeros(max((o + len(block_unknowns[i]) * len(block_unknowns[j])
                        for (i, j), o in pairs.items()), default=0), dtype=bool)
    hit[np.asarray(tgt, dtype=np.int64)] = True
    new_blocks, pos = [], []
    for b, u in enumerate(block_unknowns):
        m = len(u)
        has_diag = hit[pairs[(b, b)] + np.arange(m) * (m + 1)]
        q = np.concatenate([np.flatnonzero(has_diag), np.flatnonzero(~has_diag)])  # new -> old
        inv = np.empty(m, dtype=np.int64)
        inv[q] = np.arange(m)
        pos.append(inv)
        new_blocks.append(np.asarray(u)[q])
    remap = np.arange(hit.size, dtype=np.int64)
    for (i, j), o in pairs.items():
        bi, bj = len(block_unknowns[i]), len(block_unknowns[j])
        remap[o:o + bi * bj] = o + (pos[i][:, None] * bj + pos[j][None, :]).ravel()
    return new_blocks, remap


#: symbolic plans by pattern (:func:`elimination_plan`), most recent last
_PLANS: "OrderedDict[tuple, tuple]" = OrderedDict()
_PLANS_LOCK = threading.Lock()
#: patterns kept: a design study cycles through a few (one per topology)
PLAN_CACHE_SIZE = 8
#: and at most this much memory [bytes] (a 10^4-element chain's plan takes ~60 MB)
PLAN_CACHE_BYTES = 256 * 2 ** 20


def clear_plan_cache() -> None:
    """Forget the symbolic plans kept by :func:`elimination_plan` (the next
    solve of every pattern builds its plan again)."""
    with _PLANS_LOCK:
        _PLANS.clear()


def _nbytes(obj) -> int:
    """Bytes of the arrays of a plan (and of its LDL^T plan)."""
    if obj is None:
        return 0
    if isinstance(obj, np.ndarray):
        return obj.nbytes
    return sum(_nbytes(getattr(obj, f.name)) for f in fields(obj)
               if f.name == "ldl" or isinstance(getattr(obj, f.name), np.ndarray))


def _pattern_key(block_unknowns, pairs: dict, order, tgt, src, symmetric: bool,
                 real_weights: bool) -> tuple:
    """Everything :func:`elimination_plan` depends on except the weights' values
    (exact bytes, so that equal keys are equal patterns)."""
    as_bytes = lambda v: np.ascontiguousarray(v, dtype=np.int64).tobytes()  # noqa: E731
    sizes = [len(u) for u in block_unknowns]
    pk = np.array([(i, j, o) for (i, j), o in pairs.items()], dtype=np.int64)
    return (bool(symmetric), bool(real_weights), as_bytes(sizes),
            as_bytes(np.concatenate([np.asarray(u) for u in block_unknowns]) if sizes else []),
            pk.tobytes(), as_bytes(order), as_bytes(tgt), as_bytes(src))


def elimination_plan(block_unknowns, pairs: dict, order, scatter, *,
                     symmetric: bool = False) -> EliminationPlan:
    """Symbolic block elimination: offsets of the fill-in and the steps.

    The symbolic work depends on the pattern only (the blocks, the order and
    the assembly map's targets and sources), not on the weights, which hold
    the geometry and the scales of a model.  The last
    :data:`PLAN_CACHE_SIZE` patterns (within :data:`PLAN_CACHE_BYTES`) are
    kept, so that the variants of a design study (same topology, other
    lengths, sections or stiffnesses) and repeated solves of one model only
    gather their weights into it.

    Parameters
    ----------
    block_unknowns : sequence of (b_i,) int arrays
        The unknowns of each block.
    pairs : dict (i, j) -> int
        Offset of every nonzero block of ``K`` in the flat storage (row-major
        ``b_i x b_j``); the block pattern is symmetric.
    order : sequence of int
        Elimination order of the blocks.
    scatter : tuple (tgt, src, w)
        The assembly map into that storage.
    symmetric : bool, optional
        ``K`` is complex symmetric at every frequency: :func:`solve_chunk`
        may take the LDL^T path (each block's unknowns with a structurally
        zero diagonal are then ordered last).
    """
    tgt, src, w = scatter
    w = np.asarray(w)
    real_w = bool(np.all(np.imag(w) == 0))
    key = _pattern_key(block_unknowns, pairs, order, tgt, src, symmetric, real_w)
    with _PLANS_LOCK:
        hit = _PLANS.get(key)
        if hit is not None:
            _PLANS.move_to_end(key)
    if hit is None:
        hit = _symbolic_plan(block_unknowns, pairs, order, tgt, src, symmetric,
                             ldl=symmetric and real_w)
        size = _nbytes(hit[0]) + _nbytes(hit[1]) + sum(len(k) for k in key[2:])
        with _PLANS_LOCK:
            _PLANS[key] = hit + (size,)
            while _PLANS and (len(_PLANS) > PLAN_CACHE_SIZE or
                              sum(v[2] for v in _PLANS.values()) > PLAN_CACHE_BYTES):
                _PLANS.popitem(last=False)
    template, widx = hit[:2]
    ldl = template.ldl
    if ldl is not None:
        ldl = _with(ldl, weights=np.ascontiguousarray(np.real(w)[widx], dtype=float))
    return _with(template, scatter_w=np.asarray(w, dtype=complex), ldl=ldl)


def _with(obj, **changes):
    """A copy of a frozen plan with some fields replaced (what
    ``dataclasses.replace`` gives, without re-running ``__init__`` over its
    two dozen fields: the plans have no ``__post_init__``)."""
    import copy
    new = copy.copy(obj)
    for k, v in changes.items():
        object.__setattr__(new, k, v)
    return new


def _symbolic_plan(block_unknowns, pairs: dict, order, tgt, src, symmetric: bool, ldl: bool):
    """The plan of :func:`elimination_plan` with placeholder weights (with a
    :class:`SparseLDLPlan` if ``ldl``), and the positions in the map's
    weights of the LDL^T plan's weights (None without)."""
    if symmetric:
        block_unknowns, remap = _zero_diagonals_last(block_unknowns, pairs, tgt)
        tgt = remap[np.asarray(tgt, dtype=np.int64)]
    bs = np.array([len(u) for u in block_unknowns], dtype=np.int64)
    off = dict(pairs)
    flat = int(max((o + bs[i] * bs[j] for (i, j), o in off.items()), default=0))
    adj: list[set] = [set() for _ in bs]
    for i, j in off:
        if i != j:
            adj[i].add(j)
    done = np.zeros(bs.size, bool)
    off_pp, nbr_ptr, nbr_blk, off_pj, off_jp, upd_ptr, upd_off = [], [0], [], [], [], [0], []
    for p in order:
        nbrs = sorted(j for j in adj[p] if not done[j])
        off_pp.append(off[(p, p)])
        for j in nbrs:
            nbr_blk.append(j)
            off_pj.append(off[(p, j)])
            off_jp.append(off[(j, p)])
        for i in nbrs:
            for j in nbrs:
                if (i, j) not in off:            # fill-in
                    off[(i, j)] = flat
                    flat += int(bs[i] * bs[j])
                    adj[i].add(j)
                upd_off.append(off[(i, j)])
        nbr_ptr.append(len(nbr_blk))
        upd_ptr.append(len(upd_off))
        done[p] = True
    as_int = lambda v: np.asarray(v, dtype=np.int64)        # noqa: E731
    ldl, widx = _sparse_ldl_plan(bs, off, order, block_unknowns, as_int(tgt), as_int(src)) \
        if ldl else (None, None)
    return EliminationPlan(
        size=int(bs.sum()), flat_size=flat, bsize=bs,
        perm=np.concatenate([np.asarray(u, dtype=np.int64) for u in block_unknowns]),
        ustart=np.concatenate([[0], np.cumsum(bs)[:-1]]).astype(np.int64),
        order=as_int(order), off_pp=as_int(off_pp), nbr_ptr=as_int(nbr_ptr),
        nbr_blk=as_int(nbr_blk), off_pj=as_int(off_pj), off_jp=as_int(off_jp),
        upd_ptr=as_int(upd_ptr), upd_off=as_int(upd_off),
        pair_i=as_int([k[0] for k in pairs]), pair_j=as_int([k[1] for k in pairs]),
        pair_off=as_int(list(pairs.values())), scatter_tgt=as_int(tgt),
        scatter_src=as_int(src), scatter_w=np.zeros(0, dtype=complex), ldl=ldl), widx


def _sparse_ldl_plan(bs, off: dict, order, block_unknowns, tgt: np.ndarray, src: np.ndarray):
    """The scalar pattern of ``K`` in elimination order and its symbolic
    factor (placeholder weights), and the positions of its terms in the map."""
    ustart = np.concatenate([[0], np.cumsum(bs)[:-1]]).astype(np.int64)
    q = np.concatenate([ustart[p] + np.arange(bs[p]) for p in order]) if len(order) else \
        np.zeros(0, dtype=np.int64)
    newpos = np.empty(q.size, dtype=np.int64)
    newpos[q] = np.arange(q.size)
    size = int(q.size)
    # (row, col) of every flat position that the assembly map fills
    flat = int(max((o + bs[i] * bs[j] for (i, j), o in off.items()), default=0))
    row_of = np.full(flat, -1, dtype=np.int64)
    col_of = np.full(flat, -1, dtype=np.int64)
    for (i, j), o in off.items():
        r, c = np.divmod(np.arange(bs[i] * bs[j]), bs[j])
        row_of[o:o + r.size] = newpos[ustart[i] + r]
        col_of[o:o + r.size] = newpos[ustart[j] + c]
    R, C = row_of[tgt], col_of[tgt]
    R, C, q, (key, Ar, Ac, (Lp, Li, Rp, Rj, Rk)) = _fewer_flops_order(R, C, q, size)
    up = Ac >= Ar                                                  # the stored upper triangle
    Ur, Uc = Ar[up], Ac[up]
    keep = C >= R
    perm_blocks = np.concatenate([np.asarray(u, dtype=np.int64) for u in block_unknowns]) \
        if len(block_unknowns) else np.zeros(0, dtype=np.int64)
    Ap = np.searchsorted(Ur, np.arange(size + 1)).astype(np.int64)
    pos = np.searchsorted(key[up], R[keep] * size + C[keep])
    by_row = np.argsort(pos, kind="stable")
    pos = pos[by_row]
    widx = np.flatnonzero(keep)[by_row]
    from ._kernel_impl import ldl_panels
    Pp, Pt = ldl_panels(Lp, Li, Rp, Rj, Rk)
    return SparseLDLPlan(perm=perm_blocks[q], Ap=Ap, Ai=Uc.astype(np.int64), Lp=Lp, Li=Li,
                         Rp=Rp, Rj=Rj, Rk=Rk, Pp=Pp, Pt=Pt, src=np.ascontiguousarray(src[widx]),
                         weights=np.zeros(0),
                         qptr=np.searchsorted(pos, np.arange(Uc.size + 1)).astype(np.int64)), widx


def _sorted_unique(a: np.ndarray) -> np.ndarray:
    """``np.unique`` of an integer array by one sort (NumPy 2's hash-based
    ``unique`` took ~25 ms on the 300 000 keys of a 1000-element chain)."""
    a = np.sort(a)
    return a[np.concatenate([[True], a[1:] != a[:-1]])] if a.size else a


def _symbolic(R, C, size: int):
    """Symmetric pattern of the entries ``(R, C)`` (sorted keys ``R * size + C``
    and their rows and columns) and its :func:`ldl_symbolic` factor."""
    from ._kernel_impl import ldl_symbolic
    key = _sorted_unique(np.concatenate([R * size + C, C * size + R]))
    Ar, Ac = np.divmod(key, size)
    return key, Ar, Ac, ldl_symbolic(size, np.searchsorted(Ar, np.arange(size + 1)),
                                     Ac.astype(np.int64))


def _factor_flops(symbolic) -> int:
    """Multiply-adds of the LDL^T with the factor pattern of a :func:`_symbolic` result."""
    c = np.diff(symbolic[3][0])
    return int((c * (c + 1) // 2).sum())


def _fewer_flops_order(R, C, q, size: int):
    """The block order, or the reverse Cuthill-McKee order of the scalar
    pattern if its factor costs fewer operations (loops: about a third less
    on the benchmark's network; trees: a sixth).  In the latter an unknown
    without a diagonal term is moved right after its first neighbour (the
    diagonal pivots need it filled in).  Returns the pattern and ``q``
    (position -> block-ordered unknown) in the chosen order, and its
    :func:`_symbolic` result."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import reverse_cuthill_mckee
    block = _symbolic(R, C, size)
    if size < 2:
        return R, C, q, block
    A = sp.csr_matrix((np.ones(R.size), (R, C)), shape=(size, size))
    A = (A + A.T).tocsr()
    A.sum_duplicates()
    rcm = np.asarray(reverse_cuthill_mckee(A, symmetric_mode=True), dtype=np.int64)
    pos = np.empty(size, dtype=np.int64)
    pos[rcm] = np.arange(size)
    no_diag = np.setdiff1d(np.arange(size), R[R == C])
    key = pos.astype(float)
    if no_diag.size:
        nnz_row = np.diff(A.indptr)
        last = np.maximum.reduceat(pos[A.indices], A.indptr[:-1]) if A.nnz else pos
        last = np.where(nnz_row > 0, last, pos)
        late = no_diag[last[no_diag] > pos[no_diag]]
        key[late] = last[late] + 0.5 + 0.25 * pos[late] / size   # right after them, in order
    order = np.argsort(key, kind="stable").astype(np.int64)
    new = np.empty(size, dtype=np.int64)
    new[order] = np.arange(size)
    rcm_symbolic = _symbolic(new[R], new[C], size)
    if _factor_flops(rcm_symbolic) < _factor_flops(block):
        return new[R], new[C], q[order], rcm_symbolic
    return R, C, q, block


#: largest assembled ``K`` [bytes, all lanes] that the LDL^T path keeps for
#: the residual; a larger one is summed again from its terms there
KEEP_K_BYTES = 4 * 2 ** 20
#: largest work arrays [bytes] at sixteen lanes for which the LDL^T path runs
#: sixteen frequencies side by side instead of eight: each index of the
#: pattern is then read once for twice the frequencies, while the arrays
#: still stay in cache (solves 1.1-1.5 times faster on System 1 and a
#: 10-element chain, 185 and 554 KB; no gain at 1.7 MB, 30 elements, and
#: 7 % slower at 5.6 MB, 100 elements: measured in one process, the two
#: kernels alternating)
WIDE_LANES_BYTES = 2 ** 20


def _ldl_rows(plan: "EliminationPlan", n_src: int, k: int, lanes: int) -> list[int]:
    """Rows of the LDL^T path's work arrays (:class:`LDLWorkspace`): ``K``
    (none above :data:`KEEP_K_BYTES`), ``L``, ``D^-1``, ``D``, the work
    vector, the source values, right-hand sides, solutions and residuals
    (two rows per complex entry), and the row sums."""
    s, n = plan.ldl, plan.size
    keep = s.Ai.size if 16 * lanes * s.Ai.size <= KEEP_K_BYTES else 0
    return [2 * m for m in (keep, s.Li.size, n, n, n, n_src, n * k, n * k, n * k)] + [n]


def ldl_lanes(plan: "EliminationPlan", n_src: int, k: int) -> int:
    """Frequencies that the LDL^T path factorises side by side for ``plan``:
    sixteen where their work arrays fit in :data:`WIDE_LANES_BYTES`, else
    eight (:data:`~pipefsi.solve._kernel_impl.LANES`)."""
    from ._kernel_impl import LANES
    wide = 2 * LANES
    return wide if 8 * wide * sum(_ldl_rows(plan, n_src, k, wide)) <= WIDE_LANES_BYTES else LANES
#: relative residual above which the LDL^T path refines a solution once
REFINE_TOL = 1e-14
#: a pivot at most this times the sum of ``|re| + |im|`` over its row of ``K``
#: (at least the row's largest modulus) marks the frequency as nearly
#: singular for the LDL^T path (residual ``inf``: the caller solves it with
#: pivoting); about 500 rounding errors
PIVOT_TOL = 1e-13


class LDLWorkspace:
    """Work arrays of the LDL^T path of :func:`solve_chunk`, reused from chunk to chunk.

    The factor of :attr:`lanes` frequencies (:func:`ldl_lanes`) and
    its lane arrays depend on the plan, the number of source values and the
    right-hand sides per frequency, not on the chunk's length: one
    workspace serves every chunk of a sweep (a fresh factor for every chunk
    of a large network cost as much as a fifth of its solve, in page faults
    and zeroing).  Not shared between threads.

    Parameters
    ----------
    plan : EliminationPlan
        A plan with an LDL^T part (:attr:`EliminationPlan.ldl`).
    n_src : int
        Source values per frequency.
    k : int
        Right-hand sides per frequency.

    Attributes
    ----------
    lanes : int
        Frequencies factorised side by side (:func:`ldl_lanes`).
    arrays : tuple of ndarray
        ``K`` (no rows when above :data:`KEEP_K_BYTES`), ``L``, ``D^-1``,
        ``D``, the work vector, the source values, the right-hand sides,
        solutions and residuals as ``(2 * entries, lanes)`` floats, and the
        row sums ``(size, lanes)``.
    nbytes : int
    """

    def __init__(self, plan: EliminationPlan, n_src: int, k: int):
        if plan.ldl is None:
            raise ValueError("LDLWorkspace: the plan has no LDL^T part (K is not symmetric)")
        from . import buffers
        self.plan, self.n_src, self.k = plan, int(n_src), int(k)
        self.lanes = ldl_lanes(plan, self.n_src, self.k)
        rows = _ldl_rows(plan, self.n_src, self.k, self.lanes)
        # one zeroed buffer, cut into the arrays
        self._buffer = buffers.take((sum(rows), self.lanes), float)
        self._buffer[...] = 0.0
        ends = np.cumsum([0] + rows)
        self.arrays = tuple(self._buffer[a:b] for a, b in zip(ends[:-1], ends[1:]))
        self.nbytes = self._buffer.nbytes

    def fits(self, plan: EliminationPlan, n_src: int, k: int) -> bool:
        """Whether this workspace serves a solve of ``plan`` with these sizes."""
        return (self.arrays is not None and plan is self.plan and int(n_src) == self.n_src
                and int(k) == self.k)

    def release(self) -> None:
        """Give the arrays back to :mod:`pipefsi.solve.buffers` (the
        workspace is unusable afterwards)."""
        from . import buffers
        if self.arrays is not None:
            self.arrays = None
            buffers.give(self._buffer)
            self._buffer = None


def solve_chunk(plan: EliminationPlan, values: np.ndarray, b: np.ndarray, *,
                logdet: bool = False, pivoting: bool | None = None,
                workspace: LDLWorkspace | None = None, out: np.ndarray | None = None):
    """Assemble, factorise and solve at every frequency of a chunk.

    Parameters
    ----------
    plan : EliminationPlan
    values : (n, n_src) complex
        The assembly map's source values at each frequency.
    b : (n, size, k) complex
        Scaled right-hand sides (in the unknowns' order).
    logdet : bool
        Also return ``log det K`` per frequency (up to multiples of ``2 pi i``).
    pivoting : bool, optional
        True: LU with partial pivoting inside each block, frequency by
        frequency.  False (the default where the plan has a
        :class:`SparseLDLPlan`): sparse LDL^T with diagonal pivots, one
        step of iterative refinement where the residual exceeds
        :data:`REFINE_TOL`.  Either way the residual tells
        the caller where to solve again with full pivoting.
    workspace : LDLWorkspace, optional
        The LDL^T path's work arrays, from an earlier chunk of the same
        sweep (made here when not given or when they do not fit).
    out : (n, size, k) complex, optional
        Receives the solutions (C-contiguous).

    Returns
    -------
    x : (n, size, k) complex
    residual : (n,) float
        Relative residual (``inf`` where the solution is not finite).
    logdet : (n,) complex, only with ``logdet``
    """
    from ._kernel_impl import lane_kernels, solve_all
    n, size, k = b.shape
    if np.shape(values)[0] != n or size != plan.size:
        raise ValueError(f"solve_chunk: {np.shape(values)[0]} frequencies of source values and "
                         f"right-hand sides of shape {b.shape} for a plan of size {plan.size}")
    if pivoting is None:
        pivoting = plan.ldl is None
    if not pivoting and plan.ldl is None:
        raise ValueError("the LDL^T path needs a symmetric plan")
    if out is not None and (out.shape != b.shape or out.dtype != complex
                            or not out.flags.c_contiguous):
        raise ValueError(f"solve_chunk: out must be a C-contiguous complex array of shape "
                         f"{b.shape}, got {out.dtype} {out.shape}")
    res = np.empty(n)
    ld = np.zeros(n, dtype=complex)
    values = np.ascontiguousarray(values, dtype=complex)
    x = np.empty((n, size, k), dtype=complex) if out is None else out
    if not pivoting:
        s = plan.ldl
        if workspace is None or not workspace.fits(plan, values.shape[1], k):
            workspace = LDLWorkspace(plan, values.shape[1], k)
        solve_all_ldl = lane_kernels(workspace.lanes)["solve_all_ldl"]
        solve_all_ldl(values, np.ascontiguousarray(b, dtype=complex), x, s.perm, res, ld,
                      bool(logdet), REFINE_TOL, PIVOT_TOL, s.Ap, s.Ai, s.qptr, s.Lp, s.Li,
                      s.Rj, s.Rk, s.Pp, s.Pt, s.src, s.weights, *workspace.arrays)
    else:
        perm = plan.perm
        y = np.ascontiguousarray(b[:, perm, :], dtype=complex).reshape(n, size * k)
        solve_all(values, y, res, ld, bool(logdet), plan.flat_size,
                  plan.bsize, plan.ustart, plan.order, plan.off_pp, plan.nbr_ptr, plan.nbr_blk,
                  plan.off_pj, plan.off_jp, plan.upd_ptr, plan.upd_off, plan.pair_i,
                  plan.pair_j, plan.pair_off, plan.scatter_tgt, plan.scatter_src,
                  plan.scatter_w, k)
        x[:, perm, :] = y.reshape(n, size, k)
        # a solution that is not finite is never reported as solved (NaN and
        # inf propagate through the sum); the LDL^T kernel's residual checks
        # the same sum of its solutions itself
        res[~np.isfinite(x.sum(axis=(1, 2)))] = np.inf
    return (x, res, ld) if logdet else (x, res)


def work_bytes(plan: EliminationPlan, k: int = 1, *, pivoting: bool | None = None) -> int:
    """Work memory of :func:`solve_chunk` beyond its arguments and results [bytes].

    The block path keeps the factors and an unfactorised copy of one
    frequency; the LDL^T path, of :func:`ldl_lanes` frequencies: its
    :class:`LDLWorkspace` (``K``, its factor, the source values, right-hand
    sides, solutions and residuals).
    """
    if pivoting is None:
        pivoting = plan.ldl is None
    if pivoting:
        return 2 * 16 * plan.flat_size + 16 * 3 * plan.size * max(k, 1)
    n_src = int(plan.scatter_src.max()) + 1 if plan.scatter_src.size else 0
    k = max(k, 1)
    lanes = ldl_lanes(plan, n_src, k)
    return 8 * lanes * sum(_ldl_rows(plan, n_src, k, lanes))


def multiply(plan: EliminationPlan, values: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``K x`` at every frequency, ``K`` assembled from ``values`` (n, n_src).

    ``values`` may be any linear combination of source values (the assembly
    is linear): the Cauchy combination of :meth:`NodalSystem.source_values`
    gives ``dK/domega x``.

    Parameters
    ----------
    plan : EliminationPlan
    values : (n, n_src) complex
    x : (n, size, k) complex

    Returns
    -------
    (n, size, k) complex
    """
    from ._kernel_impl import multiply_all
    n, size, k = x.shape
    perm = plan.perm
    xp = np.ascontiguousarray(x[:, perm, :]).reshape(n, size * k).astype(complex, copy=False)
    out = np.empty_like(xp)
    multiply_all(np.ascontiguousarray(values, dtype=complex), xp, out, plan.flat_size,
                 plan.bsize, plan.ustart, plan.pair_i, plan.pair_j, plan.pair_off,
                 plan.scatter_tgt, plan.scatter_src, plan.scatter_w, k)
    y = np.empty((n, size, k), dtype=complex)
    y[:, perm, :] = out.reshape(n, size, k)
    return y
