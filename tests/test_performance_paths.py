"""The optimised code paths give the same results as the plain ones.

* ``field_matrices`` (many lengths, shared matrix powers) equals the
  per-matrix closed form ``field_matrix`` and inverts by ``T(-l)``;
* the assembled ``G`` holds ``-D^-1 Q T(h) Q^T D`` and ``I`` in every piece's
  rows (checked against ``field_matrix`` and the rotation, computed here);
* the frequency-vectorised march equals one sparse LU per frequency, for
  chains, branches, orifices, accumulators, open ends, every excitation
  kind, complex frequencies, any chunking and frequency order;
* models with loops fall back to sparse LU.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import pipefsi as pf
from pipefsi.elements.straight import (
    field_matrices,
    field_matrix,
    line_properties,
    max_wavenumber,
)
from pipefsi.errors import SolverError
from pipefsi.solve import frf
from pipefsi.solve.system import GlobalSystem

EXAMPLES = ["system1.toml", "tee.toml", "system2.toml", "hose_accumulator.toml"]


def _example(name, examples_dir=None):
    from pathlib import Path
    return pf.io.load(Path(__file__).resolve().parents[1] / "examples" / name)


def _tube(loss=0.02):
    steel = pf.Material(density=7850.0, youngs_modulus=207e9, poisson_ratio=0.3,
                        loss_factor=loss, name="steel")
    return pf.Section(inner_diameter=16.5e-3, material=steel, wall_thickness=1.2e-3, name="tube")


def _chain3d(n=8, seed=3):
    """A 3-D chain with a different turn at every node, springs and a mass."""
    rng = np.random.default_rng(seed)
    tube = _tube()
    oil = pf.Fluid(density=870.0, bulk_modulus=1.4e9)
    d = np.array([1.0, 0.0, 0.0])
    pos = [np.zeros(3)]
    for _ in range(n):
        p = np.cross(d, rng.standard_normal(3))
        p /= np.linalg.norm(p)
        a = math.radians(rng.uniform(20, 70))
        d = math.cos(a) * d + math.sin(a) * p
        pos.append(pos[-1] + rng.uniform(0.2, 0.5) * d)
    nodes = [pf.Node("N0", tuple(pos[0]), fixed="all", fluid="closed")]
    for i in range(1, n + 1):
        nodes.append(pf.Node(f"N{i}", tuple(pos[i]), springs={"ux": 2e5, "uy": 1e5, "uz": 3e5},
                             mass=0.3 if i == 4 else 0.0, fluid="closed" if i == n else None))
    els = [pf.Pipe(f"E{i}", f"N{i}", f"N{i + 1}", tube) for i in range(n)]
    return pf.Model(oil, nodes, els, name="chain3d")


def _tree():
    """Branched tree: tee with a side branch, a restrained mid node, an orifice,
    an accumulator at a branch end, an open end; elements pointing both ways."""
    tube = _tube(0.0)
    oil = pf.Fluid(density=870.0, bulk_modulus=1.4e9, viscosity=0.03)
    acc = pf.Accumulator(precharge_pressure=0.2e6, precharge_volume=0.2e-3, mean_pressure=1e6,
                         neck_length=0.04, neck_diameter=0.01, mass=1.0)
    nodes = [
        pf.Node("A", (0.0, 0.0, 0.0), fixed="all", fluid="closed"),
        pf.Node("B", (0.7, 0.0, 0.0), springs={"uy": 1e5, "uz": 1e5}, dampers={"uy": 20.0}),
        pf.Node("T", (1.2, 0.0, 0.0), mass=0.5),
        pf.Node("C", (1.2, 0.6, 0.0), fixed=("ux", "uz"), springs={"uy": 5e4}),
        pf.Node("D", (1.2, 1.1, 0.3), fixed="all", fluid="closed", accumulator=acc),
        pf.Node("E", (1.9, 0.0, 0.0)),
        pf.Node("E2", (1.9, 0.0, 0.0), springs={"uy": 1e5, "uz": 1e5}),
        pf.Node("F", (1.9, 0.0, 0.8), fixed="all", fluid="open"),
    ]
    els = [
        pf.Pipe("P1", "A", "B", tube),
        pf.Pipe("P2", "T", "B", tube),            # points towards the line start
        pf.Pipe("P3", "T", "C", tube),
        pf.Pipe("P4", "D", "C", tube),
        pf.Pipe("P5", "T", "E", tube),
        pf.Orifice("O1", "E", "E2", resistance=3e8, inertance=1e5),
        pf.Pipe("P6", "E2", "F", tube),
    ]
    return pf.Model(oil, nodes, els, name="tree")


def _loop():
    tube = _tube()
    oil = pf.Fluid(density=870.0, bulk_modulus=1.4e9)
    nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid="closed"),
             pf.Node("B", (0.5, 0, 0)), pf.Node("C", (0.5, 0.5, 0)),
             pf.Node("D", (0, 0.5, 0), fixed="all")]
    els = [pf.Pipe("P1", "A", "B", tube), pf.Pipe("P2", "B", "C", tube),
           pf.Pipe("P3", "C", "D", tube), pf.Pipe("P4", "D", "B", tube)]
    return pf.Model(oil, nodes, els, name="loop")


# ------------------------------------------------------------- field matrices
@pytest.mark.parametrize("example", EXAMPLES)
def test_field_matrices_equal_closed_form(example):
    model = _example(example)
    omega = np.concatenate([2 * np.pi * np.linspace(0.0, 2000.0, 23),
                            2 * np.pi * np.linspace(1.0, 2000.0, 7) * (1 + 0.4j), [1e-9]])
    for sec in model.sections:
        p = line_properties(sec, model.fluid)
        k = float(max_wavenumber(p, np.array([2 * np.pi * 2000.0]))[0])
        lengths = np.array([0.0, 1e-3, 0.5 / k, 1.0 / k, 3.0 / k, 0.4])
        T, Tr = field_matrices(p, omega, lengths, reverse=True)
        # compare in scaled units (the matrix entries span 1e12 in SI)
        d = GlobalSystem(model, 2 * np.pi * 2000.0).scale
        ratio = d[None, :] / d[:, None]
        for j, L in enumerate(lengths):
            for A, B in ((T[:, j], field_matrix(p, omega, L)), (Tr[:, j], field_matrix(p, omega, -L))):
                err = np.abs((A - B) * ratio).max(axis=(1, 2)) / np.abs(B * ratio).max(axis=(1, 2))
                # same formula re-associated: differences are rounding of entries
                # bounded by e^3 (|lambda| l <= 3 or less), well below 1e-13
                assert err.max() < 1e-13
            # T(l) T(-l) = I independently of the closed form's algebra; rounding in
            # the product is bounded by 14 eps |T|_max |T^-1|_max (entries of the two
            # factors grow like e^(|lambda| l) and cancel), 100x margin
            Ts, Trs = T[:, j] * ratio, Tr[:, j] * ratio
            prod = np.einsum("nij,njk->nik", Ts, Trs)
            bound = 100 * 14 * 2.2e-16 * np.abs(Ts).max(axis=(1, 2)) * np.abs(Trs).max(axis=(1, 2))
            assert np.all(np.abs(prod - np.eye(14)).max(axis=(1, 2)) <= bound)


# ------------------------------------------------------------- assembly
@pytest.mark.parametrize("which", ["system1.toml", "tee.toml", "chain3d"])
def test_assembled_piece_rows_are_rotated_field_matrices(which):
    model = _chain3d() if which == "chain3d" else _example(which)
    sysm = GlobalSystem(model, 2 * np.pi * 1200.0)
    w = 2 * np.pi * 730.0 * (1 + 0.05j)
    G = sysm.matrix(w).toarray()
    d = sysm.scale
    row = 0
    for mesh in sysm.meshes.values():
        if mesh.kind != "line":
            row += 14
            continue
        T = field_matrix(mesh.props, np.array([w]), mesh.piece_length)[0]
        Tg = (mesh.Q @ T @ mesh.Q.T) * (d[None, :] / d[:, None])
        for i in range(mesh.pieces):
            s = mesh.first_station + i
            rows = slice(row, row + 14)
            blk0 = G[rows, 14 * s:14 * (s + 1)]
            blk1 = G[rows, 14 * (s + 1):14 * (s + 2)]
            # exact closed forms of the same functions, so differences are rounding
            assert np.abs(blk0 + Tg).max() <= 1e-13 * np.abs(Tg).max()
            assert np.array_equal(blk1, np.eye(14))
            row += 14


# ------------------------------------------------------------- march vs splu
def _cases():
    yield "system1", _example("system1.toml"), ["C2:fy", "C1:fx", "H0:mz"]
    yield "tee", _example("tee.toml"), None
    yield "system2", _example("system2.toml"), None
    yield "hose_accumulator", _example("hose_accumulator.toml"), None
    yield "chain3d", _chain3d(), ["N4:fy", "N8:q", "N2:mx"]
    yield "tree", _tree(), ["T:fz", "C:fy", "F:p", "E2:fx", "B:q"]


@pytest.mark.parametrize("case", list(_cases()), ids=lambda c: c[0])
def test_march_equals_sparse_lu(case):
    _, model, excite = case
    sysm = GlobalSystem(model, 2 * np.pi * 1500.0)
    assert frf.march_supported(sysm)
    if excite is None:
        excite = [f"{nd.name}:fy" for nd in model.nodes if "uy" not in nd.fixed][:3]
    omega = np.concatenate([2 * np.pi * np.linspace(0.5, 1500.0, 97),
                            2 * np.pi * np.linspace(1.0, 1500.0, 9) * (1 - 0.05j)])

    def rhs(w):
        return np.stack([sysm.rhs(w, e) for e in excite], axis=2)
    ref = frf.solve_states_splu(sysm, omega, rhs)
    x = frf.solve_states(sysm, omega, rhs, method="march")
    # both are backward-stable solutions of the same G; their difference is
    # bounded by cond(G) * rounding, measured below 3e-12 on these models
    err = np.abs(x - ref).max(axis=1) / np.abs(ref).max(axis=1)
    assert err.max() < 1e-9


def test_march_chunking_and_order(monkeypatch):
    model = _tree()
    sysm = GlobalSystem(model, 2 * np.pi * 900.0)
    omega = 2 * np.pi * np.linspace(1.0, 900.0, 61)

    def rhs(w):
        return sysm.rhs(w, "T:fy")[:, :, None]
    full = frf.solve_states(sysm, omega, rhs)
    monkeypatch.setattr(frf, "CHUNK", 7)
    calls = []
    chunked = frf.solve_states(sysm, omega, rhs, progress=lambda a, b: calls.append((a, b)))
    perm = np.random.default_rng(0).permutation(omega.size)
    shuffled = frf.solve_states(sysm, omega[perm], rhs)
    scale = np.abs(full).max(axis=1)
    # chunks change which steps re-orthonormalise (the growth bound follows the
    # chunk's largest frequency), so results agree to rounding times exp(GROWTH)
    assert (np.abs(chunked - full).max(axis=1) / scale).max() < 1e-10
    assert (np.abs(shuffled - full[perm]).max(axis=1) / scale[perm]).max() < 1e-10
    assert calls[-1] == (61, 61) and len(calls) == 9


def test_memory_bounds_chunk(monkeypatch):
    sysm = GlobalSystem(_chain3d(), 2 * np.pi * 1000.0)
    plan = frf._plan(sysm)
    per = 16 * (14 * 7 + 7 * 7 + (2 * 14 + 7)) * sysm.n_stations   # stored per frequency
    monkeypatch.setattr(frf, "MEMORY", 40 * per)
    assert plan._layout(1) == (40, None)
    monkeypatch.setattr(frf, "MEMORY", 4 * per)      # < 16 frequencies: block checkpoints
    n, block = plan._layout(1)
    assert block == frf._BLOCK and n >= 1


@pytest.mark.parametrize("which", ["chain3d", "tree"])
def test_checkpointed_march_equals_full(monkeypatch, which):
    # big models keep only block-end bases and march each block again backwards;
    # force that path with a tiny memory budget and short blocks
    model = _chain3d(12) if which == "chain3d" else _tree()
    sysm = GlobalSystem(model, 2 * np.pi * 1500.0)
    omega = 2 * np.pi * np.concatenate([np.linspace(1.0, 1500.0, 37), [700.0 * (1 - 0.1j)]])
    exc = "N6:fy" if which == "chain3d" else "C:fy"
    rng = np.random.default_rng(2)
    V = rng.standard_normal((sysm.size, 2)) + 1j * rng.standard_normal((sysm.size, 2))

    def rhs(w):
        return np.concatenate([sysm.rhs(w, exc)[:, :, None],
                               np.broadcast_to(V, (w.shape[0],) + V.shape)], axis=2)
    full = frf.solve_states(sysm, omega, rhs)
    ld_full = frf.log_determinant(sysm, omega)
    monkeypatch.setattr(frf, "MEMORY", 1)
    monkeypatch.setattr(frf, "_BLOCK", 5)
    assert frf._plan(sysm)._layout(3)[1] == 5
    ck = frf.solve_states(sysm, omega, rhs)
    # chunks of one frequency change the re-orthonormalisation pattern only
    err = np.abs(ck - full).max(axis=1) / np.abs(full).max(axis=1)
    assert err.max() < 1e-10
    d = frf.log_determinant(sysm, omega) - ld_full     # imaginary part modulo 2 pi
    assert np.abs(np.exp(d) - 1.0).max() < 1e-10


def test_loops_fall_back_to_sparse_lu():
    sysm = GlobalSystem(_loop(), 2 * np.pi * 500.0)
    assert not frf.march_supported(sysm)
    omega = 2 * np.pi * np.linspace(1.0, 500.0, 5)

    def rhs(w):
        return sysm.rhs(w, "B:fz")[:, :, None]
    assert np.array_equal(frf.solve_states(sysm, omega, rhs),
                          frf.solve_states_splu(sysm, omega, rhs))
    with pytest.raises(ValueError):
        frf.solve_states(sysm, omega, rhs, method="march")


def test_frequency_response_unchanged_through_march():
    model = _example("system1.toml")
    f = np.linspace(2.0, 600.0, 40)
    H = pf.frequency_response(model, f, excite="C2:fy", respond=["ACC:p", "H@0.3:uy", "C1:fy"])
    sysm = GlobalSystem(model, 2 * np.pi * f.max())
    x = frf.solve_states_splu(sysm, 2 * np.pi * f, lambda w: sysm.rhs(w, "C2:fy")[:, :, None])
    from pipefsi.quantities import evaluate
    states = sysm.station_states(x[:, :, 0])
    for r in ("H@0.3:uy", "C1:fy"):
        ref = evaluate(sysm, states, 2 * np.pi * f, r, excitation="C2:fy")
        assert np.abs(H[r].values - ref).max() < 1e-9 * np.abs(ref).max()


def test_singular_system_raises_in_march():
    # a pipe free in every direction has rigid-body modes: G(0) is singular
    tube = _tube(0.0)
    oil = pf.Fluid(density=870.0, bulk_modulus=1.4e9)
    model = pf.Model(oil, [pf.Node("A", (0, 0, 0), fluid="closed"),
                           pf.Node("B", (1, 0, 0), fluid="closed")],
                     [pf.Pipe("P", "A", "B", tube)])
    sysm = GlobalSystem(model, 2 * np.pi * 100.0)
    with pytest.raises(SolverError):
        frf.solve_states(sysm, np.array([0.0, 10.0]), lambda w: sysm.rhs(w, "A:fx")[:, :, None])


@pytest.mark.parametrize("case", [c for c in _cases() if c[0] in ("system1", "tee", "chain3d", "tree")],
                         ids=lambda c: c[0])
def test_march_with_sources_on_every_row(case):
    # right-hand sides on element rows too (as Beyn's random probes have): the
    # piece sources enter the march as particular terms
    _, model, _ = case
    sysm = GlobalSystem(model, 2 * np.pi * 1200.0)
    rng = np.random.default_rng(5)
    V = rng.standard_normal((sysm.size, 4)) + 1j * rng.standard_normal((sysm.size, 4))
    omega = 2 * np.pi * np.concatenate([np.linspace(3.0, 1200.0, 41), [400.0 * (1 + 0.3j)]])

    def rhs(w):
        return np.broadcast_to(V, (w.shape[0],) + V.shape).copy()
    ref = frf.solve_states_splu(sysm, omega, rhs)
    x = frf.solve_states(sysm, omega, rhs, method="march")
    # same bound as test_march_equals_sparse_lu
    err = np.abs(x - ref).max(axis=1) / np.abs(ref).max(axis=1)
    assert err.max() < 1e-9


@pytest.mark.parametrize("case", list(_cases()), ids=lambda c: c[0])
def test_log_determinant_equals_sparse_lu_up_to_a_constant(case):
    # the march's log det G (for the argument principle) against the sparse LU
    # factors' (eigen.logdet): the difference must not depend on omega
    import scipy.sparse.linalg as spl

    from pipefsi.solve.eigen import logdet
    _, model, _ = case
    sysm = GlobalSystem(model, 2 * np.pi * 1200.0)
    t = np.arange(25)
    z = 2 * np.pi * np.concatenate([np.linspace(5.0, 1200.0, 25) + 30j,
                                    np.linspace(1200.0, 5.0, 25) - 17j + 3j * np.sin(t)])
    ref = np.array([logdet(spl.splu(sysm.matrix(zz))) for zz in z])
    d = frf.log_determinant(sysm, z) - ref
    spread_re = np.abs(d.real - d.real[0]).max()
    spread_im = np.abs(np.angle(np.exp(1j * (d.imag - d.imag[0])))).max()
    # |log det| ~ 50-140 here; both sums of ~n logs of well-conditioned
    # factors: rounding ~ n eps |log| ~ 1e-12 at most (measured 2e-13)
    assert spread_re < 1e-10 and spread_im < 1e-10
