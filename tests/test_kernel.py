"""The compiled eliminations (pipefsi.solve.kernel) against independent solvers.

Both paths -- the sparse LDL^T of a symmetric ``K`` (the default) and the
block LU with pivoting inside the blocks -- against scipy's SuperLU on the
sparse ``K`` (partial pivoting over the whole matrix, another code), NumPy's
dense ``slogdet`` for the determinant, a dense symbolic elimination for the
factor's pattern, and the NumPy block elimination of
:class:`~pipefsi.solve.nodal.Factorisation`.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse.linalg as spl

import pipefsi as pf
from pipefsi.solve.kernel import elimination_plan, solve_chunk
from pipefsi.solve.nodal import NodalSystem

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import models  # noqa: E402


def _ladder(n: int = 6) -> pf.Model:
    """n rungs between two rails: n - 1 loops (fill-in in the elimination)."""
    oil, tube = models.materials()
    clamp = {"ux": 1e5, "uy": 1e5, "uz": 1e5}
    nodes, els = [], []
    for i in range(n):
        for side, y in (("L", 0.0), ("R", 0.4)):
            pos = (0.3 * i, y, 0.05 * (i % 3))
            nodes.append(pf.Node(f"{side}{i}", pos, fixed="all") if i == 0
                         else pf.Node(f"{side}{i}", pos, springs=clamp))
        els.append(pf.Pipe(f"R{i}", f"L{i}", f"R{i}", tube))
        if i:
            els += [pf.Pipe(f"A{i}", f"L{i - 1}", f"L{i}", tube),
                    pf.Pipe(f"B{i}", f"R{i - 1}", f"R{i}", tube)]
    return pf.Model(oil, nodes, els, name="ladder")


CASES = {
    "chain": lambda: models.chain(12),
    "tree": lambda: models.network(40),
    "loops": lambda: models.network(40, loops=True),
    "ladder": _ladder,
}


def _setup(name, nf=9, fmax=900.0):
    model = CASES[name]()
    w = 2 * np.pi * np.linspace(3.0, fmax, nf) * (1 + 0.01j)    # complex: damped-like points
    sysm = NodalSystem(model, abs(w).max(), stations="ends")
    node = model.elements[len(model.elements) // 2].start
    b = np.stack([sysm.rhs(w, f"{node}:fx"), sysm.rhs(w, f"{node}:my")], axis=2)
    return sysm, w, b


PATHS = {"ldl": False, "block-lu": True}


@pytest.mark.parametrize("path", sorted(PATHS))
@pytest.mark.parametrize("name", sorted(CASES))
def test_solution_equals_sparse_lu(name, path):
    sysm, w, b = _setup(name)
    x, res = solve_chunk(sysm.elimination_plan, sysm.source_values(w), b,
                         pivoting=PATHS[path])
    for i, wi in enumerate(w):
        ref = spl.splu(sysm.matrix(wi)).solve(b[i])
        # both backward stable on K with condition numbers up to ~1e5 here
        # (scaled unknowns): the solutions agree to ~cond * eps
        assert np.abs(x[i] - ref).max() <= 1e-9 * np.abs(ref).max()
        # and the kernel's own residual is what a backward-stable solve gives
        assert res[i] < 1e-14


@pytest.mark.parametrize("path", sorted(PATHS))
@pytest.mark.parametrize("name", sorted(CASES))
def test_log_determinant_equals_dense(name, path):
    sysm, w, b = _setup(name, nf=4)
    _, _, ld = solve_chunk(sysm.elimination_plan, sysm.source_values(w), b, logdet=True,
                           pivoting=PATHS[path])
    for i, wi in enumerate(w):
        sign, la = np.linalg.slogdet(sysm.matrix(wi).toarray())
        # real part: rounding of ~size products (size <= 400): 1e-10 absolute;
        # imaginary part only modulo 2 pi
        assert abs(ld[i].real - la) < 1e-10 * max(1.0, abs(la))
        assert abs(np.exp(1j * ld[i].imag) - sign) < 1e-9


@pytest.mark.parametrize("name", ["ladder", "loops"])
def test_equals_numpy_block_elimination(name):
    """The same algorithm in NumPy (batched LAPACK inverses): equal to rounding."""
    sysm, w, b = _setup(name)
    x, _ = solve_chunk(sysm.elimination_plan, sysm.source_values(w), b, pivoting=True)
    ref = sysm.factorise(w, logdet=False).solve(b)
    scale = np.abs(ref).max(axis=(1, 2))
    # both eliminate the same K without pivoting across blocks, so each
    # solution's error is a modest multiple of cond(K) eps: the agreement is
    # measured in those units (the NumPy path forms the pivot blocks'
    # inverses and is the less accurate one: at the frequency with
    # cond = 6e5 of "loops" it differs from SuperLU by 1.5e-10, the
    # compiled path by 6e-13, i.e. 1.2 and 0.005 cond eps)
    cond = np.array([np.linalg.cond(sysm.matrix(wi).toarray()) for wi in w])
    err = np.abs(x - ref).max(axis=(1, 2)) / scale
    assert np.all(err < 10 * cond * np.finfo(float).eps)


def test_plan_blocks_tile_the_storage():
    """Every block (fill-in included) has its own place: offsets and sizes tile
    ``[0, flat_size)`` without overlap."""
    sysm, _, _ = _setup("ladder")
    plan = sysm.elimination_plan
    used = np.zeros(plan.flat_size, dtype=int)
    blocks = set(zip(plan.pair_i, plan.pair_j, plan.pair_off))
    offs = set(plan.upd_off) | set(plan.off_pp) | set(plan.off_pj) | set(plan.off_jp)
    fill = offs - {o for _, _, o in blocks}
    assert fill, "the ladder's loops must fill in"
    for i, j, o in blocks:
        used[o:o + plan.bsize[i] * plan.bsize[j]] += 1
    assert np.all(used[:min(fill)] == 1)
    assert np.array_equal(np.sort(plan.perm), np.arange(sysm.size))


def test_singular_pivot_gives_infinite_residual():
    """An exactly singular pivot block gives no finite solution: the residual
    is inf, so that the caller solves that frequency with full pivoting."""
    plan = elimination_plan([np.array([0, 1]), np.array([2])], {(0, 0): 0, (0, 1): 4,
                                                                  (1, 0): 6, (1, 1): 8},
                            [0, 1], (np.arange(9), np.arange(9), np.ones(9)))
    K = np.array([[1.0, 2.0, 1.0], [2.0, 4.0, 0.0], [1.0, 0.0, 3.0]])    # K11 singular
    vals = np.concatenate([K[:2, :2].ravel(), K[:2, 2], K[2, :2], K[2:, 2]])[None, :]
    x, res = solve_chunk(plan, vals.astype(complex), np.ones((1, 3, 1), complex))
    assert res[0] == np.inf
    # K itself is regular: the pivoted solve succeeds where the block one cannot
    assert np.isfinite(np.linalg.solve(K, np.ones(3))).all()


def test_symmetric_singular_pivot_gives_infinite_residual():
    """The LDL^T path takes diagonal pivots: a zero leading pivot (``K[0, 0] = 0``
    of a regular ``K``) marks the frequency (residual inf) for the pivoted solve."""
    K = np.array([[0.0, 2.0, 1.0], [2.0, 4.0, 0.0], [1.0, 0.0, 3.0]])
    plan = elimination_plan([np.array([0, 1, 2])], {(0, 0): 0}, [0],
                            (np.arange(9), np.arange(9), np.ones(9)), symmetric=True)
    assert plan.ldl is not None
    x, res = solve_chunk(plan, K.ravel()[None, :].astype(complex), np.ones((1, 3, 1), complex))
    assert res[0] == np.inf
    assert np.isfinite(np.linalg.solve(K, np.ones(3))).all()


def test_zero_diagonals_are_eliminated_after_their_neighbours():
    """An unknown with a structurally zero diagonal (the pressure between the
    liquid volumes of a node) is ordered after the unknowns it couples to in
    its block: eliminated last, it has filled in, and the solve is exact."""
    K = np.array([[0.0, 1.0, 1.0], [1.0, 5.0, 0.0], [1.0, 0.0, 7.0]])
    nz = np.flatnonzero(K.ravel())
    plan = elimination_plan([np.array([0, 1, 2])], {(0, 0): 0}, [0],
                            (nz, np.arange(nz.size), np.ones(nz.size)), symmetric=True)
    assert list(plan.ldl.perm) == [1, 2, 0]
    b = np.array([1.0, 2.0, 3.0])
    x, res = solve_chunk(plan, K.ravel()[nz][None, :].astype(complex), b[None, :, None] + 0j)
    assert res[0] < 1e-15
    np.testing.assert_allclose(x[0, :, 0], np.linalg.solve(K, b), rtol=1e-14)


@pytest.mark.parametrize("name", ["ladder", "loops"])
def test_symbolic_factor_equals_dense_elimination(name):
    """The factor's pattern (ldl_symbolic) equals that of a dense boolean
    elimination of ``K``'s pattern in the same order, fill-in included."""
    sysm, _, _ = _setup(name, nf=1)
    s = sysm.elimination_plan.ldl
    n = s.Ap.size - 1
    A = np.zeros((n, n), dtype=bool)
    for i in range(n):                          # the stored upper triangle, symmetrised
        A[i, s.Ai[s.Ap[i]:s.Ap[i + 1]]] = True
    assert not np.any(np.tril(A, -1))
    A |= A.T
    for j in range(n):                          # dense symbolic elimination
        rows = np.flatnonzero(A[j + 1:, j]) + j + 1
        A[np.ix_(rows, rows)] = True
    got = np.zeros((n, n), dtype=bool)
    for j in range(n):
        got[s.Li[s.Lp[j]:s.Lp[j + 1]], j] = True
    assert np.array_equal(got, np.tril(A, -1))
    # the row structure lists the same entries, with their positions in Li
    for b in range(n):
        cols = s.Rj[s.Rp[b]:s.Rp[b + 1]]
        assert np.array_equal(cols, np.flatnonzero(got[b]))
        assert np.all(s.Li[s.Rk[s.Rp[b]:s.Rp[b + 1]]] == b)


@pytest.mark.parametrize("name", ["chain", "ladder", "loops"])
def test_panels_are_maximal_runs_with_equal_tails(name):
    """ldl_panels, checked entry by entry in Python: the panels of each row
    tile its entries, a panel's columns are consecutive and have the same
    rows from ``b`` down, and a panel cannot be extended (else the factor
    would be right but slower)."""
    sysm, _, _ = _setup(name, nf=1)
    s = sysm.elimination_plan.ldl
    tail = lambda t: list(s.Li[s.Rk[t]:s.Lp[s.Rj[t] + 1]])        # noqa: E731
    n = s.Ap.size - 1
    assert s.Pp[0] == 0 and s.Pp[-1] == s.Pt.size - 1 and s.Pt[-1] == s.Rj.size
    for b in range(n):
        starts = s.Pt[s.Pp[b]:s.Pp[b + 1] + 1]
        assert starts[0] == s.Rp[b] and starts[-1] == s.Rp[b + 1] or s.Rp[b] == s.Rp[b + 1]
        for a, e in zip(starts[:-1], starts[1:]):
            for t in range(a + 1, e):
                assert s.Rj[t] == s.Rj[t - 1] + 1 and tail(t) == tail(t - 1)
            if e < s.Rp[b + 1]:                  # the next panel could not join this one
                assert s.Rj[e] != s.Rj[e - 1] + 1 or tail(e) != tail(e - 1)
    assert s.Pt.size - 1 < s.Rj.size             # some columns do share a panel


def test_refinement_keeps_the_solution(monkeypatch):
    """Forced refinement at every frequency (REFINE_TOL < 0) still equals SuperLU."""
    import pipefsi.solve.kernel as kernel
    monkeypatch.setattr(kernel, "REFINE_TOL", -1.0)
    sysm, w, b = _setup("loops")
    x, res = solve_chunk(sysm.elimination_plan, sysm.source_values(w), b)
    for i, wi in enumerate(w):
        ref = spl.splu(sysm.matrix(wi)).solve(b[i])
        assert np.abs(x[i] - ref).max() <= 1e-9 * np.abs(ref).max()    # as above
        assert res[i] < 1e-14


@pytest.mark.parametrize("refine", [False, True])
def test_lanes_past_the_end_do_not_leak(monkeypatch, refine):
    """A chunk that is not a multiple of the lanes: every frequency equals its
    own one-frequency solve, bit for bit (the padding lanes repeat the last
    frequency; refinement is decided lane by lane)."""
    import pipefsi.solve.kernel as kernel
    sysm, w, b = _setup("tree", nf=11)
    vals = sysm.source_values(w)
    if refine:     # refine exactly the lanes whose first residual is above the median
        _, res0 = solve_chunk(sysm.elimination_plan, vals, b)
        monkeypatch.setattr(kernel, "REFINE_TOL", float(np.median(res0)))
    x, _ = solve_chunk(sysm.elimination_plan, vals, b)
    for i in range(w.size):
        xi, _ = solve_chunk(sysm.elimination_plan, vals[i:i + 1], b[i:i + 1])
        assert np.array_equal(x[i], xi[0])


def test_real_right_hand_sides_and_values_are_accepted():
    """Real probe vectors (the eigensolver's) give the same solution as complex ones."""
    sysm, w, b = _setup("tree", nf=3)
    V = np.random.default_rng(1).standard_normal((sysm.size, 3))
    vals = sysm.source_values(w)
    x_real, _ = solve_chunk(sysm.elimination_plan, vals, np.broadcast_to(V, (3,) + V.shape))
    x_cplx, _ = solve_chunk(sysm.elimination_plan, vals, np.broadcast_to(V + 0j, (3,) + V.shape))
    assert np.array_equal(x_real, x_cplx)


def _sections():
    m = pf.io.load(str(Path(__file__).resolve().parents[1] / "examples" / "system1.toml"))
    seen = {}
    for el in m.elements:
        if hasattr(el, "section") and id(el.section) not in seen:
            seen[id(el.section)] = el.section
    return m.fluid, list(seen.values())


def test_compiled_end_stiffness_equals_numpy_closed_forms():
    """The compiled straight-element end stiffness against the vectorised
    NumPy closed forms (another code of the same formulas), for System 1's
    pipe and hose sections (loss factors, laminar friction), real and
    complex frequencies and lengths of 0 to 7 halvings."""
    from pipefsi.elements.stiffness import block_nonzeros, block_segment_stiffness, doublings
    from pipefsi.elements.straight import (END_BLOCKS, end_stiffness_nonzeros, field_blocks,
                                           line_properties, max_wavenumber)
    fluid, sections = _sections()
    w = 2 * np.pi * np.concatenate([np.linspace(0.0, 1000.0, 25), [1e-3, 3e3],
                                    np.linspace(1.0, 800.0, 9) * (1 + 0.05j)])
    L = np.array([1e-3, 0.1, 0.3, 1.7, 5.0])
    eps = np.finfo(float).eps
    for sec in sections:
        p = line_properties(sec, fluid)
        kmax = float(max_wavenumber(p, np.array([abs(w).max() + 0j]))[0])
        ms = np.array([doublings(kmax, x) for x in L])
        ref = block_segment_stiffness(lambda ww, h: field_blocks(p, ww, h), END_BLOCKS, w, L,
                                      kmax, count=True, dense=False)
        new = end_stiffness_nonzeros(p, w, L, kmax, count=True)
        # compared in the scaling natural to a stiffness, |dK_ij| / sqrt(|K_ii K_jj|)
        # (independent of the units of the end displacements)
        rows, cols = block_nonzeros(END_BLOCKS)
        diag = {r: t for t, (r, c) in enumerate(zip(rows, cols)) if r == c}
        di = np.abs(ref[0][..., [diag[r] for r in rows]])
        dj = np.abs(ref[0][..., [diag[c] for c in cols]])
        rel = np.abs(new[0] - ref[0]) / np.sqrt(di * dj)
        # each join of two halves loses what the bending block's static
        # stiffness loses, a factor 8 per halving (12 EI / h^3 of the pieces
        # against 12 EI / L^3 of the whole): near omega = 0 the two codes'
        # different operation orders (tens of roundings each) differ by
        # ~eps 8^m times that (measured: 4e-16 at m = 0; 1.2e-8 at m = 6 and
        # 2.2e-8 at m = 7, both at 0.001-1 Hz); 1000 eps 8^m bounds it
        bound = 1000 * eps * 8.0 ** ms
        assert np.all(rel.max(axis=(0, 2)) <= bound), (rel.max(axis=(0, 2)), bound)
        assert np.all(np.abs(np.exp(new[1] - ref[1]) - 1) <= bound[None, :])
        assert np.array_equal(new[2], ref[2])
        # without log D (the forced response's call): the same K, bit for bit
        K_only, ld0 = end_stiffness_nonzeros(p, w, L, kmax, logdet=False)
        assert np.array_equal(K_only, new[0]) and not np.any(ld0)


def _lane_field_blocks():
    """A compiled wrapper of the kernel's lane helpers for scalar arguments:
    every lane the same value, lane 0 returned (``(3, 4)`` complex: the
    blocks ``T11, T12, T22`` of one piece)."""
    import numba as nb

    from pipefsi.elements import _straight_kernel as sk
    from pipefsi.solve._simd import vlane, vsplat

    @nb.njit
    def lanes(z):
        return vsplat(z.real), vsplat(z.imag)

    @nb.njit
    def run(bending, sigma, pi, h, coef, out):
        s1, s2 = sk._roots(lanes(sigma), lanes(pi))
        a0, a1, d0, d1 = sk._coefficients(s1, s2, sk._sqrt(s1), sk._sqrt(s2), h)
        if bending:
            T = sk._bending_field(a0, a1, d0, d1, lanes(coef[0]), lanes(coef[1]),
                                  lanes(coef[2]), lanes(coef[3]))
        else:
            Cb = (lanes(coef[0]), lanes(coef[1]), lanes(coef[2]), lanes(coef[3]))
            Mb = (lanes(coef[4]), lanes(coef[5]), lanes(coef[6]), lanes(coef[7]))
            T = sk._axial_field(a0, a1, d0, d1, Cb, Mb)
        for b in range(3):
            for i in range(4):
                out[b, i] = complex(vlane(T[b][i][0], 0), vlane(T[b][i][1], 0))
        return abs(complex(vlane(s1[0], 0), vlane(s1[1], 0))), \
            abs(complex(vlane(s2[0], 0), vlane(s2[1], 0)))
    return run


@pytest.mark.parametrize("block", ["bending", "axial"])
def test_field_blocks_equal_scipy_expm(block):
    """The compiled kernel's closed forms of one piece's field matrix
    (``a0 I + a1 A + d0 A^2 + d1 A^3`` with ``A^2``, ``A^3`` written out)
    against ``scipy.linalg.expm(A h)``, an independent algorithm (Pade with
    scaling and squaring), for damped and undamped coefficients at
    |lambda| h up to ~3 (the pieces' range)."""
    from scipy.linalg import expm
    run = _lane_field_blocks()
    rng = np.random.default_rng(5)
    out = np.zeros((3, 4), dtype=complex)
    for _ in range(40):
        eta = rng.choice([0.0, 0.05])
        z = lambda x: x * (1 + 1j * eta * rng.uniform(0.5, 1.5))         # noqa: E731
        w2 = rng.uniform(1e2, 4e7)
        if block == "bending":
            c, e, mu, rho = z(1 / 2e6), z(1 / 400.0), w2 * 1.2, w2 * 1e-5
            A = np.array([[0, 1, c, 0], [0, 0, 0, e], [-mu, 0, 0, 0], [0, -rho, -1, 0]],
                         dtype=complex)
            sigma, pi = -(rho * e + mu * c), -(mu * e) * (1.0 - rho * c)
            coef = np.array([c, e, mu, rho], dtype=complex)
        else:
            C = np.array([[z(1e-7), -z(2e-5)], [z(1e-5), -z(3e-13)]])
            M = w2 * np.array([[-0.9, -0.7], [-0.7, -2e3]], dtype=complex)
            A = np.block([[np.zeros((2, 2)), C], [M, np.zeros((2, 2))]])
            CM = C @ M
            sigma, pi = np.trace(CM), np.linalg.det(CM)
            coef = np.concatenate([C.ravel(), M.ravel()]).astype(complex)
        # the piece length: |lambda| h = 3 * uniform(0.02, 1) for the larger root
        a1, a2 = run(block == "bending", complex(sigma), complex(pi), 1.0, coef, out)
        h = rng.uniform(0.02, 1.0) * 3.0 / max(a1, a2) ** 0.5
        run(block == "bending", complex(sigma), complex(pi), h, coef, out)
        ref = expm(A * h)
        got = {"11": out[0], "12": out[1], "22": out[2]}
        for name, (r, cc) in {"11": (0, 0), "12": (0, 2), "22": (2, 2)}.items():
            blk = ref[r:r + 2, cc:cc + 2]
            # entries of very different sizes (units): each compared with
            # the row's largest |entry| of the whole T; ~|lambda h|^3 growth
            # of the rounding in the Cayley-Hamilton sum: 1e-11
            scale = np.abs(ref[r:r + 2]).max(axis=1, keepdims=True)
            assert np.all(np.abs(np.reshape(got[name], (2, 2)) - blk) <= 1e-11 * scale), name


def test_straight_kernel_lanes_are_independent():
    """The compiled end stiffness takes eight frequencies per SIMD value; a
    frequency's result must not depend on its lane nor on its neighbours
    (each lane takes its own side of every branch: the series of small
    arguments, the guarded reciprocals, the A ~ B forms), so every
    frequency evaluated alone (all lanes the same) equals, bit for bit, the
    same frequency in a mixed group: zero, tiny, low, high and complex
    frequencies side by side, with the clamped counts and log D."""
    from pipefsi.elements.straight import end_stiffness_nonzeros, line_properties, max_wavenumber
    fluid, sections = _sections()
    w = 2 * np.pi * np.array([0.0, 1e-4, 0.3, 2.0, 40.0, 333.0, 1000.0, 2500.0, 5.0 + 1j,
                              700.0 * (1 - 0.2j), 1e-3 + 1e-3j, 90.0])
    L = np.array([1e-3, 0.3, 4.0])
    for sec in sections:
        p = line_properties(sec, fluid)
        kmax = float(max_wavenumber(p, np.array([abs(w).max() + 0j]))[0])
        together = end_stiffness_nonzeros(p, w, L, kmax, count=True)
        for i in range(w.size):
            alone = end_stiffness_nonzeros(p, w[i:i + 1], L, kmax, count=True)
            for a, b in zip(alone, together):
                assert np.array_equal(a[0], b[i], equal_nan=True), (sec, w[i])
        # and shifted by three lanes
        shifted = end_stiffness_nonzeros(p, np.concatenate([w[:3], w]), L, kmax, count=True)
        for a, b in zip(shifted, together):
            assert np.array_equal(a[3:], b, equal_nan=True)


def test_element_mesh_kind_is_a_deprecated_alias_of_form():
    """``ElementMesh.form`` (line or orifice) was ``kind``: the old name still
    reads it, with a DeprecationWarning (``kind`` is the kind of a mode only)."""
    sysm, _, _ = _setup("chain", nf=1)
    mesh = next(iter(sysm.meshes.values()))
    assert mesh.form == "line"
    with pytest.warns(DeprecationWarning, match="ElementMesh.form"):
        assert mesh.kind == "line"


def test_simd_lanes_equal_numpy():
    """Each operation of the eight-lane vector type against NumPy on the same
    rows (exact except where fused multiply-adds round once instead of twice:
    a few ulps of the operands' magnitude, here ~10)."""
    import numba as nb

    from pipefsi.solve._simd import (vabs, vhmax, vlane, vload, vmax, vsplat, vsqrt, vstore,
                                     vsum, vzero)

    @nb.njit(fastmath=True)
    def lanes(a, b, out):
        for i in range(a.shape[0]):
            x = vload(a, i)
            y = vload(b, i)
            vstore(out, 5 * i, x * y - (2.0 * x) / y + 1)
            vstore(out, 5 * i + 1, vmax(x, y) + vzero())
            vstore(out, 5 * i + 2, vsqrt(vabs(x)) - vsplat(3))
            vstore(out, 5 * i + 3, -x + y)
            w = vzero()
            for l in range(8):
                out[5 * i + 4, l] = vlane(y, l)
            w = w + x
            out[5 * i + 4, 0] += 0.0 * vsum(w)
        return vsum(vload(a, 0)), vhmax(vload(b, 1))

    rng = np.random.default_rng(3)
    a, b = rng.standard_normal((4, 8)) * 10, rng.standard_normal((4, 8)) + 3.0
    b[1, 5] = np.nan                                  # vhmax ignores a NaN lane
    out = np.zeros((20, 8))
    s, m = lanes(a, b, out)
    ref = np.empty_like(out)
    ref[0::5], ref[1::5] = a * b - 2 * a / b + 1, np.fmax(a, b)
    ref[2::5], ref[3::5], ref[4::5] = np.sqrt(abs(a)) - 3, b - a, b
    ok = np.isfinite(ref)
    assert np.allclose(out[ok], ref[ok], rtol=1e-14, atol=1e-13)
    assert abs(s - a[0].sum()) < 1e-13 and m == np.nanmax(b[1])


def test_rotation_candidates_equal_the_meshgrid_construction():
    """The vectorised candidates of the assembly map against the per-nonzero
    grids they replaced (each end's 3x3 blocks of u and theta and its zeta)."""
    from pipefsi.solve.nodal import _rotation_candidates
    grp = np.array([0, 0, 0, 1, 1, 1, 2] * 2) + np.repeat([0, 3], 7)
    members = [np.flatnonzero(grp == g) for g in range(6)]
    rng = np.random.default_rng(0)
    rows, cols = rng.integers(0, 14, 60), rng.integers(0, 14, 60)
    aa, bb, tt = [], [], []
    for t, (i, j) in enumerate(zip(rows, cols)):
        A, B = np.meshgrid(members[grp[i]], members[grp[j]], indexing="ij")
        aa.append(A.ravel())
        bb.append(B.ravel())
        tt.append(np.full(A.size, t))
    for got, ref in zip(_rotation_candidates(rows, cols), (aa, bb, tt)):
        assert np.array_equal(got, np.concatenate(ref))


@pytest.mark.parametrize("path", sorted(PATHS))
def test_non_finite_input_is_never_reported_solved(path):
    """A NaN or inf in the source values or the right-hand side of one
    frequency gives that frequency an infinite residual (so the caller
    solves it again or raises), and leaves the others alone."""
    sysm, w, b = _setup("tree", nf=9)
    vals = sysm.source_values(w)
    used = int(sysm.elimination_plan.ldl.src[0])     # a source value both paths read
    for bad_vals, bad_b in ((np.nan, 0.0), (np.inf, 0.0), (0.0, np.nan)):
        v, bb = vals.copy(), b.copy()
        v[4, used] += bad_vals
        bb[4, 3, 0] += bad_b
        _, res = solve_chunk(sysm.elimination_plan, v, bb, pivoting=PATHS[path])
        assert res[4] == np.inf
        assert np.all(res[np.arange(9) != 4] < 1e-14)


def test_simd_hash_pins_the_kernel_cache():
    """numba keys each compiled module's cache (the LDL^T kernels, the
    straight element's kernel) on that file only: their recorded hash
    of _simd.py must be updated (changing the file, so that its cache is
    rebuilt) whenever the vector intrinsics change."""
    import hashlib

    import pipefsi.elements._straight_kernel as straight
    import pipefsi.solve._kernel_impl as impl
    src = Path(impl.__file__).with_name("_simd.py").read_text(encoding="utf-8")
    digest = hashlib.sha256(src.replace("\r\n", "\n").encode("utf-8")).hexdigest()
    for mod in (impl, straight):
        assert mod.SIMD_SOURCE_SHA256 == digest, (
            f"_simd.py changed: set SIMD_SOURCE_SHA256 in {mod.__name__} to {digest}")


@pytest.mark.parametrize("name", sorted(CASES))
def test_sixteen_lanes_equal_eight_bit_for_bit(name):
    """The LDL^T path compiled for 16 lanes (the same functions against a
    second instance of the vector intrinsics) does, lane for lane, the
    operations of the 8-lane one: equal solutions, residuals and log
    determinants bit for bit, for two right-hand sides, with log det, at
    complex frequencies, whatever the lanes beside a frequency (25
    frequencies: full and partial groups of both widths)."""
    from pipefsi.solve import kernel
    from pipefsi.solve._kernel_impl import LANES, lane_kernels
    sysm, w, b = _setup(name, nf=25)
    plan, vals = sysm.elimination_plan, np.ascontiguousarray(sysm.source_values(w))
    s = plan.ldl
    out = {}
    for lanes in (LANES, 2 * LANES):
        rows = kernel._ldl_rows(plan, vals.shape[1], b.shape[2], lanes)
        buf = np.zeros((sum(rows), lanes))
        ends = np.cumsum([0] + rows)
        arrays = tuple(buf[a:c] for a, c in zip(ends[:-1], ends[1:]))
        x, res, ld = np.empty_like(b), np.empty(w.size), np.zeros(w.size, complex)
        lane_kernels(lanes)["solve_all_ldl"](
            vals, np.ascontiguousarray(b), x, s.perm, res, ld, True, kernel.REFINE_TOL,
            kernel.PIVOT_TOL, s.Ap, s.Ai, s.qptr, s.Lp, s.Li, s.Rj, s.Rk, s.Pp, s.Pt, s.src,
            s.weights, *arrays)
        out[lanes] = (x, res, ld)
    for a, c in zip(out[LANES], out[2 * LANES]):
        assert np.array_equal(a, c)
    assert np.all(out[LANES][1] < 1e-14)


def test_lane_instances_are_built_once_whatever_the_threads(monkeypatch):
    """Threads that ask at once for the kernels of a new lane count get one
    set of clones, bound to one instance of the intrinsics, loaded once (a
    race once gave each thread its own module, the clones bound to one that
    sys.modules no longer held); an instance asked for another width hands
    the canonical module's instance.  Width 4 is used by nothing else (the
    clones are only compiled when called, which this test does not do)."""
    import sys
    import threading

    from pipefsi.solve import _kernel_impl as impl
    from pipefsi.solve import _simd
    loads = []
    real_load = _simd._load

    def counting_load(width):
        loads.append(width)
        return real_load(width)
    monkeypatch.setattr(_simd, "_load", counting_load)
    monkeypatch.setattr(_simd, "_INSTANCES", {})
    monkeypatch.setattr(impl, "_WIDE", {})
    gate = threading.Barrier(4)
    got = []

    def ask():
        gate.wait()
        got.append(impl.lane_kernels(4))
    threads = [threading.Thread(target=ask) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert loads == [4] and all(g is got[0] for g in got)
    four = sys.modules["pipefsi.solve._simd4"]
    assert four is _simd.instance(4) and four.WIDTH == 4
    assert four.instance(8) is _simd and four.instance(4) is four
    assert got[0]["solve_all_ldl"].py_func.__globals__["vload"] is four.vload


def test_lanes_follow_the_size_of_the_work_arrays():
    """Sixteen lanes where their work arrays fit in WIDE_LANES_BYTES (System
    1, a short chain), eight above (a 100-element network); the workspace
    takes that count, and work_bytes is the workspace's own size."""
    from pipefsi.solve import kernel
    from pipefsi.solve._kernel_impl import LANES
    for model, lanes in ((models.chain(8), 2 * LANES), (models.network(100), LANES)):
        sysm = NodalSystem(model, 2 * np.pi * 1000.0, stations="ends")
        plan = sysm.elimination_plan
        assert kernel.ldl_lanes(plan, sysm.n_sources, 1) == lanes
        ws = kernel.LDLWorkspace(plan, sysm.n_sources, 1)
        assert ws.lanes == lanes and ws.arrays[0].shape[1] == lanes
        assert ws.nbytes == kernel.work_bytes(plan, 1)
        ws.release()


def test_chunk_shapes_are_checked():
    sysm, w, b = _setup("chain", nf=3)
    with pytest.raises(ValueError, match="frequencies"):
        solve_chunk(sysm.elimination_plan, sysm.source_values(w)[:2], b)


_DETERMINISM = """
import sys, numpy as np
sys.path.insert(0, {bench!r})
import models
from pipefsi.solve.nodal import NodalSystem
from pipefsi.solve.kernel import solve_chunk
m = models.network(40, loops=True)
s = NodalSystem(m, 2 * np.pi * 900, stations="ends")
w = 2 * np.pi * np.linspace(3, 900, 37) * (1 + 0.01j)
b = s.rhs(w, m.elements[5].start + ":fx")[:, :, None]
v = s.source_values(w)
x1, _ = solve_chunk(s.elimination_plan, v, b)
x2, _, ld = solve_chunk(s.elimination_plan, v, b, pivoting=True, logdet=True)
np.save(sys.argv[1], np.concatenate([x1.ravel(), x2.ravel(), ld]))
"""


@pytest.mark.slow
def test_fresh_and_cached_kernels_give_identical_bits(tmp_path):
    """A kernel compiled in this run and the same kernel loaded from numba's
    cache give the same bits (both paths and the log-determinant): the
    compiled code allows no reassociation, which let LLVM sum differently
    from one compilation to the next (4e-15 apart; a resumed sweep is
    compared bit for bit with a fresh one)."""
    import os
    import subprocess
    script = tmp_path / "run.py"
    script.write_text(_DETERMINISM.format(bench=str(Path(__file__).resolve().parents[1]
                                                    / "benchmarks")))
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    for i in (1, 2):                   # 1 compiles (and writes the cache), 2 loads it
        subprocess.run([sys.executable, str(script), str(tmp_path / f"x{i}.npy")], env=env,
                       check=True, timeout=600)
    assert np.array_equal(np.load(tmp_path / "x1.npy"), np.load(tmp_path / "x2.npy"))


def _plan_arrays(plan):
    import dataclasses
    out = {}
    for fld in dataclasses.fields(plan):
        v = getattr(plan, fld.name)
        if fld.name == "ldl" and v is not None:
            out.update({f"ldl.{k}": a for k, a in _plan_arrays(v).items()})
        elif fld.name != "ldl":
            out[fld.name] = v
    return out


@pytest.mark.parametrize("name", ["chain", "loops"])
def test_cached_plan_equals_a_fresh_one(name, monkeypatch):
    """A variant with the same pattern (other lengths and stiffnesses: other
    weights) takes the symbolic plan from the cache; every array of its plan
    equals the one built without the cache, and so does the solution
    (bit for bit: the same kernel on the same arrays).  Lengths doubled
    exactly (a power of two), so that equal segments stay equal."""
    import dataclasses

    import pipefsi.solve.kernel as kernel
    base = CASES[name]()
    variant = pf.Model(base.fluid, [dataclasses.replace(
        nd, position=tuple(2.0 * np.asarray(nd.position))) for nd in base.nodes],
        base.elements, name="variant")
    w = 2 * np.pi * np.linspace(3.0, 700.0, 11) * (1 + 0.01j)
    plans = {}
    for cached in (True, False):
        if not cached:
            monkeypatch.setattr(kernel, "_PLANS", kernel.OrderedDict())
            monkeypatch.setattr(kernel, "PLAN_CACHE_SIZE", 0)
        NodalSystem(base, abs(w).max(), stations="ends").elimination_plan   # fills the cache
        n_cached = len(kernel._PLANS)
        sysm = NodalSystem(variant, abs(w).max(), stations="ends")
        sysm.elimination_plan
        assert len(kernel._PLANS) == n_cached                  # a hit, or nothing cached
        node = variant.elements[2].start
        b = sysm.rhs(w, f"{node}:fx")[:, :, None]
        plans[cached] = (_plan_arrays(sysm.elimination_plan),
                         solve_chunk(sysm.elimination_plan, sysm.source_values(w), b)[0])
    (pc, xc), (pn, xn) = plans[True], plans[False]
    assert pc.keys() == pn.keys()
    for key in pc:
        assert np.array_equal(np.asarray(pc[key]), np.asarray(pn[key])), key
    assert np.array_equal(xc, xn)
    # and the weights did change with the geometry (the test would be empty otherwise)
    p0 = NodalSystem(base, abs(w).max(), stations="ends").elimination_plan
    assert not np.array_equal(p0.ldl.weights, pc["ldl.weights"])


def test_plan_cache_tells_patterns_apart():
    """Two models with different patterns never share a plan."""
    a = NodalSystem(CASES["tree"](), 2e3, stations="ends").elimination_plan
    b = NodalSystem(CASES["loops"](), 2e3, stations="ends").elimination_plan
    assert a.size != b.size or a.flat_size != b.flat_size or \
        not np.array_equal(a.ldl.Li, b.ldl.Li)


def test_plan_cache_keeps_to_its_memory_budget(monkeypatch):
    """A plan over the byte budget is not kept (nor are older ones beyond it)."""
    import pipefsi.solve.kernel as kernel
    monkeypatch.setattr(kernel, "_PLANS", kernel.OrderedDict())
    NodalSystem(CASES["tree"](), 2e3, stations="ends").elimination_plan
    assert len(kernel._PLANS) == 1
    size = next(iter(kernel._PLANS.values()))[2]
    assert size > 100_000                       # the arrays are counted
    monkeypatch.setattr(kernel, "PLAN_CACHE_BYTES", size - 1)
    NodalSystem(CASES["loops"](), 2e3, stations="ends").elimination_plan
    assert len(kernel._PLANS) <= 1 and all(v[2] <= size - 1 for v in kernel._PLANS.values())


@pytest.mark.parametrize("name", ["chain", "loops"])
def test_residual_from_terms_equals_kept_k(name, monkeypatch):
    """The LDL^T path's residual from a kept K and from K summed again from
    its terms (large systems): the same operations, so the same solutions
    and residuals bit for bit, refinement included."""
    import pipefsi.solve.kernel as kernel
    sysm, w, b = _setup(name)
    out = []
    for keep in (2 ** 62, 0):
        monkeypatch.setattr(kernel, "KEEP_K_BYTES", keep)
        monkeypatch.setattr(kernel, "REFINE_TOL", 0.0)       # refine every lane
        out.append(solve_chunk(sysm.elimination_plan, sysm.source_values(w), b))
    assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])
    assert np.all(out[0][1] < 1e-14)


_EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("name", sorted(p.name for p in _EXAMPLES.glob("*.toml")) + ["ladder"])
def test_symmetric_from_the_parts_equals_the_assembled_test(name):
    """NodalSystem.symmetric (each kernel and the point terms, tested apart)
    against the definition on the assembled K at a generic complex
    frequency: K - K^T within 1e-13 of max |K|.  The examples hold
    hoses, bends, orifices, accumulators, viscoelastic walls and mean
    flows in a pipe and in bends (the non-symmetric cases)."""
    model = _ladder() if name == "ladder" else pf.io.load(_EXAMPLES / name)
    sysm = NodalSystem(model, 2 * np.pi * 500.0, stations="ends")
    K = sysm.matrix(2 * np.pi * 500.0 * complex(0.61, 0.043)).toarray()
    # symmetric systems reach |K - K^T| ~ 1e-16 max|K| here, the flow one ~1e-3:
    # the 1e-13 threshold of the definition is far from both
    by_definition = bool(np.abs(K - K.T).max() <= 1e-13 * np.abs(K).max())
    assert sysm.symmetric == by_definition
    assert by_definition == (name not in ("pipe_with_flow.toml", "bend_with_flow.toml"))


def test_a_non_reciprocal_part_makes_the_system_non_symmetric():
    """A kernel whose end stiffness is not symmetric, and point terms that
    are not, are each found (the LDL^T path would otherwise solve the
    symmetric part of K and its residual, on the upper triangle, would not
    see it)."""
    from dataclasses import dataclass

    from pipefsi.solve.nodal import kernel_is_reciprocal
    sysm = NodalSystem(models.chain(3), 2 * np.pi * 500.0, stations="ends")
    key = sysm._group_keys[0]
    kern = sysm._kernels[key]

    rows, cols = kern.nonzeros
    off = int(np.flatnonzero(rows != cols)[0])

    @dataclass(frozen=True, eq=False)
    class Skewed(type(kern)):
        def stiffness(self, omega, lengths, kmax, **kw):
            K, *rest = super().stiffness(omega, lengths, kmax, **kw)
            K = K.copy()
            K[..., off] *= 1 + 1e-9                # one entry of a symmetric pair
            return (K, *rest)
    skew = Skewed(**{f: getattr(kern, f) for f in kern.__dataclass_fields__})
    w = sysm.omega_max
    assert kernel_is_reciprocal(kern, w, sysm._kmax[key])
    assert not kernel_is_reciprocal(skew, w, sysm._kmax[key])
    assert sysm.symmetric
    pts = NodalSystem(models.chain(3), 2 * np.pi * 500.0, stations="ends")
    off = np.flatnonzero(pts._pt_rows != pts._pt_cols)[0]
    pts._pt_coef = pts._pt_coef.copy()
    pts._pt_coef[off, 0] *= 1 + 1e-9
    assert not pts.symmetric


def test_buffer_pool_never_shares_a_buffer():
    """Two buffers taken at once are distinct memory; a buffer given back is
    handed out again (the pool's purpose); arrays not from the pool, and a
    buffer given twice, are ignored; the pool keeps at most POOL_BYTES."""
    from pipefsi.solve import buffers
    buffers.clear()
    a = buffers.take((100, 7))
    b = buffers.take((100, 7))
    assert not np.shares_memory(a, b)
    raw = a.base
    buffers.give(a)
    buffers.give(a)                                     # twice: once in the pool
    c = buffers.take((50, 7))
    d = buffers.take((50, 7))
    assert c.base is raw and d.base is not raw          # the one free buffer, once
    buffers.give(np.empty((100, 7), dtype=complex))     # not from the pool: ignored
    e = buffers.take((100, 7))
    assert e.base is not raw and not np.shares_memory(e, b)
    big = [buffers.take((buffers.POOL_BYTES // 64,), np.uint8) for _ in range(80)]
    for x in big:
        buffers.give(x)
    assert sum(r.nbytes for r in buffers._FREE) <= buffers.POOL_BYTES
    huge = buffers.take((buffers.POOL_BYTES // 2,), np.uint8)  # above a quarter: never pooled
    buffers.give(huge)
    assert all(r is not huge.base for r in buffers._FREE)
    buffers.clear()


def test_buffers_are_aligned_to_cache_lines():
    """Every buffer starts at a multiple of ALIGN bytes (a lane array's rows
    are one cache line each only then): fresh, reused after another size
    was taken from it, and above the pooled size; and it is writable over
    its whole length (the alignment never cuts it short)."""
    from pipefsi.solve import buffers
    buffers.clear()
    arrays = [buffers.take((37, 3), float), buffers.take((5,), np.uint8),
              buffers.take((buffers.POOL_BYTES // 16 + 1,), complex)]
    first = arrays[0]
    buffers.give(first)
    arrays.append(buffers.take((13, 8), float))             # the same raw buffer again
    assert arrays[-1].base is first.base
    for a in arrays:
        assert a.ctypes.data % buffers.ALIGN == 0
        assert a.flags.c_contiguous and a.flags.writeable
        a[...] = 1
        assert a.base.nbytes >= a.nbytes
    buffers.clear()


def test_iter_states_reuse_gives_the_same_solutions():
    """Solutions yielded in one reused buffer (chunk after chunk, copied by
    the caller) equal those of new arrays per chunk, bit for bit, on a
    sweep of several chunks; without ``reuse`` every chunk's array stays
    valid after the next."""
    from pipefsi.solve import frf
    sysm, _, _ = _setup("tree", nf=1)
    w = 2 * np.pi * np.linspace(3.0, 900.0, 700)
    step = frf.chunk_size(sysm)
    node = sysm.model.elements[5].start
    rhs = lambda ww: sysm.rhs(ww, f"{node}:fy")                     # noqa: E731
    kept = list(frf.iter_states(sysm, w, rhs))
    assert len(kept) >= 2 or step >= w.size
    again = [(i, x.copy()) for i, x in frf.iter_states(sysm, w, rhs, reuse=True)]
    for (i1, x1), (i2, x2) in zip(kept, again):
        assert np.array_equal(i1, i2) and np.array_equal(x1, x2)
    ref = frf.solve_states(sysm, w, rhs)
    assert np.array_equal(np.concatenate([x for _, x in kept]), ref)


def test_end_rotation_is_the_state_rotation_at_the_end_rows():
    """The segments take each end's rotation from the element's 14-state
    rotation at the rows of u, theta and zeta: equal to end_rotation."""
    from pipefsi.solve.nodal import _END_ROWS
    from pipefsi.state import end_rotation, state_rotation
    rng = np.random.default_rng(3)
    for _ in range(5):
        R = np.linalg.qr(rng.standard_normal((3, 3)))[0]
        Q = state_rotation(R)
        assert np.array_equal(Q[_END_ROWS[:, None], _END_ROWS[None, :]], end_rotation(R))


def test_assembly_map_canonical_form_equals_numpy():
    """The compiled canonical order of the assembly terms (two stable
    counting sorts) and the starts of the runs of duplicates, against
    NumPy's stable argsort of the combined key: the same permutation and
    runs (hence the same sums), with many duplicates and an empty input."""
    from pipefsi.solve._nodal_impl import canonical
    rng = np.random.default_rng(3)
    for n, n_tgt, n_src in ((0, 1, 1), (1, 1, 1), (500, 40, 30), (5000, 3000, 700)):
        tgt = rng.integers(0, n_tgt, n).astype(np.int64)
        src = rng.integers(0, n_src, n).astype(np.int64)
        val = rng.standard_normal(n)
        key = tgt * n_src + src
        order = np.argsort(key, kind="stable")
        k = key[order]
        first = np.flatnonzero(np.concatenate([[True], k[1:] != k[:-1]])) if n else \
            np.zeros(0, dtype=np.int64)
        data = np.add.reduceat(val[order], first) if n else np.zeros(0)
        got_order, got_first = canonical(tgt, src, n_src)
        assert np.array_equal(got_order, order) and np.array_equal(got_first, first)
        assert np.array_equal(np.add.reduceat(val[got_order], got_first) if n else
                              np.zeros(0), data)


def test_vector_exp_and_sqrt_match_the_scalar_functions():
    """The straight kernel's vector complex ``exp`` and ``sqrt`` against
    numba's scalar ``np.exp`` and ``np.sqrt`` (which the lanes outside their
    ranges still call) on random arguments over the whole vector ranges and
    the special values: within 2.5 eps of the modulus (msun's exp, sin and
    cos are each within one unit in the last place, and the product
    e^re cos(im) adds one rounding: measured 1.9 eps; the root's
    sqrt(a^2 + b^2) for hypot: 1.2 eps), the same signed zeros, and the
    lanes out of range (huge, tiny, inf, NaN) equal bit for bit."""
    import numba as nb

    from pipefsi.elements import _straight_kernel as sk
    from pipefsi.solve._simd import WIDTH, vlane, vset, vzero

    @nb.njit
    def vector(zr, zi, which, outr, outi):
        for g in range(0, zr.size, WIDTH):
            a, b = vzero(), vzero()
            for lane in range(WIDTH):
                a = vset(a, lane, zr[g + lane])
                b = vset(b, lane, zi[g + lane])
            r, i = sk._exp((a, b)) if which == 0 else sk._sqrt((a, b))
            for lane in range(WIDTH):
                outr[g + lane] = vlane(r, lane)
                outi[g + lane] = vlane(i, lane)

    @nb.njit
    def scalar(zr, zi, which, outr, outi):
        for k in range(zr.size):
            z = complex(zr[k], zi[k])
            e = np.exp(z) if which == 0 else np.sqrt(z)
            outr[k] = e.real
            outi[k] = e.imag

    rng = np.random.default_rng(11)
    special = np.array([[0.0, 0.0], [-0.0, -0.0], [0.0, 1.0], [-1.0, 0.0], [-1.0, -0.0],
                        [1e-200, 1e-200], [1e200, 3.0], [800.0, 1.0], [1.0, 2e5],
                        [np.inf, 0.0], [np.nan, 1.0], [-750.0, 0.5], [-0.0, 2.0],
                        [3.0, -0.0], [1e-170, 0.0], [0.0, -1e-170], [0.0, np.nan],
                        [-0.0, np.nan], [np.nan, 0.0], [2.0, np.inf]])
    sign = lambda n: rng.choice([-1.0, 1.0], n)                       # noqa: E731
    for which in (0, 1):
        parts = [special]
        for scale in (1e-5, 1e-2, 1.0, 3.0, 30.0):
            parts.append(rng.uniform(-scale, scale, (4000, 2)))
        if which == 0:      # the vector ranges: |Re| <= 700, |Im| <= 1e5
            parts.append(np.column_stack([rng.uniform(-700, 700, 8000),
                                          rng.uniform(-1e5, 1e5, 8000)]))
        else:               # parts over [1e-150, 1e150], each magnitude and sign
            parts.append(np.column_stack([sign(8000) * 10.0 ** rng.uniform(-150, 150, 8000),
                                          sign(8000) * 10.0 ** rng.uniform(-150, 150, 8000)]))
        z = np.concatenate(parts)
        z = z[:z.shape[0] // WIDTH * WIDTH]
        zr, zi = np.ascontiguousarray(z[:, 0]), np.ascontiguousarray(z[:, 1])
        got = [np.empty(zr.size) for _ in range(2)]
        ref = [np.empty(zr.size) for _ in range(2)]
        vector(zr, zi, which, *got)
        scalar(zr, zi, which, *ref)
        g, r = np.empty(zr.size, dtype=complex), np.empty(zr.size, dtype=complex)
        g.real, g.imag = got
        r.real, r.imag = ref
        fin = np.isfinite(r) & (r != 0)
        assert np.all(np.abs(g[fin] - r[fin]) <= 2.5 * np.finfo(float).eps * np.abs(r[fin]))
        n_sp = special.shape[0]
        for k in (0, 1):       # the special values: the same bits, NaN included
            assert np.array_equal(got[k][:n_sp], ref[k][:n_sp], equal_nan=True)
            assert np.array_equal(np.signbit(got[k][:n_sp]), np.signbit(ref[k][:n_sp]))


def test_lane_helpers_take_each_branch_per_lane():
    """One group of eight lanes through the axial field block, each lane in
    another regime of ``_coefficients``: the series (|A|, |B| <= 4), roots
    apart, and nearly equal roots of either relative sign of their square
    roots (``a conj(b)`` with a negative and a positive real part), with
    equal, nearly equal and complex-conjugate eigenvalues.  Each lane equals
    the same lane evaluated alone (all eight lanes the same) bit for bit,
    and ``scipy.linalg.expm`` to 1e-11 of its largest entry (the tolerance
    of test_field_blocks_equal_scipy_expm)."""
    import numba as nb
    from scipy.linalg import expm

    from pipefsi.elements import _straight_kernel as sk
    from pipefsi.solve._simd import WIDTH, vlane, vset, vzero

    @nb.njit
    def lanes_of(z):
        re, im = vzero(), vzero()
        for lane in range(WIDTH):
            re = vset(re, lane, z[lane].real)
            im = vset(im, lane, z[lane].imag)
        return re, im

    @nb.njit
    def run(sig, pi, h, coef, out, s12):
        s1, s2 = sk._roots(lanes_of(sig), lanes_of(pi))
        a0, a1, d0, d1 = sk._coefficients(s1, s2, sk._sqrt(s1), sk._sqrt(s2), h)
        Cb = (lanes_of(coef[0]), lanes_of(coef[1]), lanes_of(coef[2]), lanes_of(coef[3]))
        Mb = (lanes_of(coef[4]), lanes_of(coef[5]), lanes_of(coef[6]), lanes_of(coef[7]))
        T = sk._axial_field(a0, a1, d0, d1, Cb, Mb)
        for lane in range(WIDTH):
            for b in range(3):
                for i in range(4):
                    out[lane, b, i] = complex(vlane(T[b][i][0], lane), vlane(T[b][i][1], lane))
            s12[lane, 0] = complex(vlane(s1[0], lane), vlane(s1[1], lane))
            s12[lane, 1] = complex(vlane(s2[0], lane), vlane(s2[1], lane))

    # C = I, M = R diag(k1, k2) R^T: A^2 has the eigenvalues k1, k2
    specs = [(-7.0, -7.0), (-7.0, -7.0 * (1 + 1e-9)), (-7.0 + 0.3j, -7.2 + 0.31j), (7.0, 7.1),
             (-7.0 + 1e-3j, -7.0 - 1e-3j), (-1.0, -1.2), (-7.0, 3.0), (6.5j, 6.6j)]
    rot = np.array([[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]])
    C = np.repeat(np.eye(2)[None], 8, axis=0).astype(complex)
    M = np.array([rot @ np.diag(k) @ rot.T for k in specs])
    CM = C @ M
    sig, pi = np.trace(CM, axis1=1, axis2=2), np.linalg.det(CM)
    coef = np.concatenate([C.reshape(8, 4), M.reshape(8, 4)], axis=1).T.copy()
    out, s12 = np.zeros((8, 3, 4), complex), np.zeros((8, 2), complex)
    run(sig, pi, 1.0, coef, out, s12)
    regimes = set()
    for lane in range(8):
        alone, s_alone = np.zeros((8, 3, 4), complex), np.zeros((8, 2), complex)
        run(np.full(8, sig[lane]), np.full(8, pi[lane]), 1.0,
            np.repeat(coef[:, lane:lane + 1], 8, axis=1).copy(), alone, s_alone)
        assert np.array_equal(alone[0], out[lane]), specs[lane]
        A = np.block([[np.zeros((2, 2)), C[lane]], [M[lane], np.zeros((2, 2))]])
        ref = expm(A)
        for b, (r, c) in enumerate(((0, 0), (0, 2), (2, 2))):
            assert np.abs(out[lane, b].reshape(2, 2) - ref[r:r + 2, c:c + 2]).max() \
                <= 1e-11 * np.abs(ref).max(), (specs[lane], b)
        a, bb = np.sqrt(s12[lane])
        big = max(abs(s12[lane, 0]), abs(s12[lane, 1]))
        regimes.add("series" if big <= 4 else "apart" if abs(s12[lane, 0] - s12[lane, 1])
                    >= 0.25 * big else "near, flipped" if (a * np.conj(bb)).real < 0
                    else "near, same side")
    assert regimes == {"series", "apart", "near, flipped", "near, same side"}
